//! Which jobs this process renders: shard I of N owns the jobs k with
//! k mod N = I. The shard comes from `--shard I/N`, or from the environment a
//! cluster sets for each task of an array (Slurm) or each pod of an Indexed
//! Job (Kubernetes).

use std::fmt;

/// Shard `index` of `count` (`index < count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// I, from 0.
    pub index: u32,
    /// N ≥ 1.
    pub count: u32,
}

/// Where the shard came from, for the log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSource {
    /// No shard asked for: every job.
    Whole,
    /// `--shard I/N`.
    Flag,
    /// `SLURM_ARRAY_TASK_ID` and the array's count or bounds.
    Slurm,
    /// `JOB_COMPLETION_INDEX` with `--shards N`.
    Kubernetes,
}

/// A shard that cannot be worked out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}\n  fix: {fix}")]
pub struct ShardError {
    /// What is wrong.
    pub message: String,
    /// What to do about it.
    pub fix: String,
}

fn shard_error(message: impl Into<String>, fix: impl Into<String>) -> ShardError {
    ShardError {
        message: message.into(),
        fix: fix.into(),
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The one shard of an unsharded run.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// A shard, if `index < count`.
    pub fn new(index: u32, count: u32) -> Option<Shard> {
        (index < count).then_some(Shard { index, count })
    }

    /// Whether job `k` belongs to this shard: `k mod N = I`.
    pub fn owns(&self, job_index: usize) -> bool {
        job_index % self.count as usize == self.index as usize
    }

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Shard, ShardError> {
        let fix = "write --shard I/N with 0 ≤ I < N, e.g. --shard 0/4";
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| shard_error(format!("--shard '{text}' is not of the form I/N"), fix))?;
        let (Ok(i), Ok(n)) = (i.trim().parse::<u32>(), n.trim().parse::<u32>()) else {
            return Err(shard_error(
                format!("--shard '{text}' is not two whole numbers I/N"),
                fix,
            ));
        };
        Shard::new(i, n)
            .ok_or_else(|| shard_error(format!("--shard {i}/{n} needs I < N (and N ≥ 1)"), fix))
    }

    /// The shard of this process: `--shard` (`flag`) first, then Slurm's
    /// array variables, then Kubernetes' `JOB_COMPLETION_INDEX` with
    /// `--shards N` (`shards`); with none of them, every job. `env` looks up
    /// an environment variable.
    ///
    /// Slurm: shard `(SLURM_ARRAY_TASK_ID − MIN) / STEP` of
    /// `SLURM_ARRAY_TASK_COUNT`, or of `(MAX − MIN) / STEP + 1` without a
    /// count; `MIN` defaults to 0 and `STEP` to 1. An array must be a range
    /// (`--array=0-7`, `--array=1-16:2`), not a list of unrelated ids.
    pub fn select(
        flag: Option<&str>,
        shards: Option<u32>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<(Shard, ShardSource), ShardError> {
        let agree = |shard: Shard, source: ShardSource| match shards {
            Some(n) if n != shard.count => Err(shard_error(
                format!(
                    "--shards {n} disagrees with the {} shards given by {}",
                    shard.count,
                    match source {
                        ShardSource::Flag => "--shard",
                        _ => "the Slurm array",
                    }
                ),
                "drop --shards, or make it match",
            )),
            _ => Ok((shard, source)),
        };
        if let Some(text) = flag {
            return agree(Shard::parse(text)?, ShardSource::Flag);
        }
        let number = |name: &str| -> Result<Option<u64>, ShardError> {
            match env(name) {
                None => Ok(None),
                Some(v) if v.trim().is_empty() => Ok(None),
                Some(v) => v.trim().parse::<u64>().map(Some).map_err(|_| {
                    shard_error(
                        format!("{name}='{v}' is not a whole number"),
                        format!("unset {name}, or pass --shard I/N"),
                    )
                }),
            }
        };
        if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let count = match (
                number("SLURM_ARRAY_TASK_COUNT")?,
                number("SLURM_ARRAY_TASK_MAX")?,
            ) {
                (Some(c), _) => c,
                (None, Some(max)) if max >= min => (max - min) / step + 1,
                _ => {
                    return Err(shard_error(
                        "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MAX is",
                        "submit with sbatch --array=0-(N-1), or pass --shard I/N",
                    ));
                }
            };
            let fix = "use a range for the array (--array=0-7 or 1-16:2), or pass --shard I/N";
            if id < min || (id - min) % step != 0 {
                return Err(shard_error(
                    format!(
                        "SLURM_ARRAY_TASK_ID {id} is not in the array's range from {min} in steps of {step}"
                    ),
                    fix,
                ));
            }
            let index = (id - min) / step;
            let shard = u32::try_from(count)
                .ok()
                .and_then(|c| Shard::new(u32::try_from(index).ok()?, c))
                .ok_or_else(|| {
                    shard_error(
                        format!(
                            "Slurm array task {id} is shard {index}, not below the count {count}"
                        ),
                        fix,
                    )
                })?;
            return agree(shard, ShardSource::Slurm);
        }
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let Some(n) = shards else {
                return Err(shard_error(
                    format!("JOB_COMPLETION_INDEX={index} is set but --shards N is not"),
                    "pass --shards N with N the Job's completions (deploy/kubernetes/), or --shard I/N",
                ));
            };
            let shard = u32::try_from(index)
                .ok()
                .and_then(|i| Shard::new(i, n))
                .ok_or_else(|| {
                    shard_error(
                        format!("JOB_COMPLETION_INDEX={index} is not below --shards {n}"),
                        "make --shards equal the Job's completions",
                    )
                })?;
            return Ok((shard, ShardSource::Kubernetes));
        }
        if let Some(n) = shards {
            return Err(shard_error(
                format!(
                    "--shards {n} is given, but no shard index (JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID)"
                ),
                "pass --shard I/N instead",
            ));
        }
        Ok((Shard::WHOLE, ShardSource::Whole))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone())
    }

    #[test]
    fn the_flag_is_parsed_and_checked() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["3/3", "1", "a/b", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let s = Shard { index: 1, count: 3 };
        let owned: Vec<usize> = (0..8).filter(|&k| s.owns(k)).collect();
        assert_eq!(owned, [1, 4, 7]);
    }

    #[test]
    fn the_environment_gives_the_shard() {
        let sel = |flag, shards, vars: &[(&str, &str)]| Shard::select(flag, shards, with(vars));
        assert_eq!(sel(None, None, &[]).unwrap().1, ShardSource::Whole);
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            sel(None, None, &slurm).unwrap(),
            (Shard { index: 2, count: 4 }, ShardSource::Slurm)
        );
        // The flag wins over the environment.
        assert_eq!(
            sel(Some("0/2"), None, &slurm).unwrap().0,
            Shard { index: 0, count: 2 }
        );
        // An array 1-7:2 (ids 1, 3, 5, 7) from its bounds.
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ];
        assert_eq!(
            sel(None, None, &stepped).unwrap().0,
            Shard { index: 2, count: 4 }
        );
        assert!(sel(None, Some(3), &slurm).is_err(), "--shards must agree");
        let k8s = [("JOB_COMPLETION_INDEX", "1")];
        assert_eq!(
            sel(None, Some(3), &k8s).unwrap(),
            (Shard { index: 1, count: 3 }, ShardSource::Kubernetes)
        );
        assert!(sel(None, None, &k8s).unwrap_err().fix.contains("--shards"));
        assert!(sel(None, Some(1), &k8s).is_err(), "index 1 of 1");
        assert!(
            sel(None, Some(3), &[]).is_err(),
            "--shards without an index"
        );
        assert!(sel(None, None, &[("SLURM_ARRAY_TASK_ID", "x")]).is_err());
        assert!(
            sel(
                None,
                None,
                &[
                    ("SLURM_ARRAY_TASK_ID", "4"),
                    ("SLURM_ARRAY_TASK_COUNT", "4")
                ]
            )
            .is_err()
        );
    }
}
