//! Who renders next: one render at a time on a blocking thread, a lane per
//! client in which a newer request supersedes an older one, and a bound on
//! how many requests wait at all.
//!
//! A request waits for the render permit only while it is its lane's newest;
//! when a newer one arrives in the same lane it gives up at once (204). So a
//! lane has at most one request waiting, and the server holds no queue
//! beyond [`Lanes::max_waiting`] waiting requests overall: one more is
//! refused (429) instead of waiting behind them. A request waits, at worst,
//! for that many renders and the one running.
//!
//! Requests that name no client (a script following the README) share one
//! lane, ordered by arrival; their `generation` is ignored. A named client's
//! lane orders by `generation` (the page counts its requests), refuses a
//! generation older than one it has seen, and drops a result that a newer
//! request made stale while it rendered; the shared lane answers every
//! render it has started, since its requests come from different scripts.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};

/// The most clients remembered; the one heard from longest ago (and not
/// waiting) is forgotten.
pub const MAX_CLIENTS: usize = 64;

/// How many requests may wait for the render permit, all lanes together.
pub const MAX_WAITING: usize = 8;

/// Why a request gets no render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refused {
    /// A newer request of its lane took its place, or it is older than one
    /// already seen (204).
    Superseded,
    /// [`Lanes::max_waiting`] requests are waiting already (429).
    Full,
}

/// The render permit, the lanes and the count of waiting requests.
pub struct Lanes {
    permit: Arc<Semaphore>,
    state: Mutex<State>,
    max_waiting: usize,
}

struct State {
    lanes: HashMap<String, Lane>,
    /// Requests holding a waiting place: one per lane at most, and explains.
    waiting: usize,
    /// The arrival number of the next request.
    next: u64,
}

struct Lane {
    /// The arrival number of the lane's newest request.
    newest: watch::Sender<u64>,
    /// The newest generation seen (named clients only).
    generation: u64,
    /// The arrival number of the request waiting in this lane, if any.
    waiting: Option<u64>,
    seen: Instant,
}

/// A render request's place in its lane, from [`Lanes::enter`]; dropping it
/// gives up the place.
pub struct Ticket<'a> {
    lanes: &'a Lanes,
    lane: String,
    arrival: u64,
    newest: watch::Receiver<u64>,
}

impl Ticket<'_> {
    /// Whether a newer request of the same lane has arrived.
    pub fn is_stale(&self) -> bool {
        *self.newest.borrow() != self.arrival
    }

    /// Whether the finished render is to be dropped: a named client's lane
    /// has a newer request (the page shows only the newest image).
    pub fn drops_result(&self) -> bool {
        !self.lane.is_empty() && self.is_stale()
    }

    /// A [`illume::Progress`] that cancels the render once its result would
    /// be dropped ([`Ticket::drops_result`]): a dragged slider's stale
    /// render stops within a tile instead of finishing for nothing.
    pub fn canceller(&self) -> Superseded {
        Superseded {
            named: !self.lane.is_empty(),
            arrival: self.arrival,
            newest: self.newest.clone(),
        }
    }

    /// Waits for the render permit; [`Refused::Superseded`] as soon as a newer
    /// request of the lane arrives.
    pub async fn wait(&mut self) -> Result<OwnedSemaphorePermit, Refused> {
        let mut watching = true;
        loop {
            if self.is_stale() {
                return Err(Refused::Superseded);
            }
            let permit = if watching {
                tokio::select! {
                    permit = self.lanes.permit.clone().acquire_owned() => permit,
                    changed = self.newest.changed() => {
                        // A lane with a waiting request is never forgotten;
                        // if it were, wait without watching.
                        watching = changed.is_ok();
                        continue;
                    }
                }
            } else {
                self.lanes.permit.clone().acquire_owned().await
            };
            let permit = permit.map_err(|_| Refused::Superseded)?;
            // Leaving the waiting place and checking that it was still ours
            // happen under one lock, so a request arriving now either
            // supersedes this one or waits behind its render.
            return if self.lanes.leave(&self.lane, self.arrival) {
                Ok(permit)
            } else {
                Err(Refused::Superseded)
            };
        }
    }
}

impl Drop for Ticket<'_> {
    fn drop(&mut self) {
        self.lanes.leave(&self.lane, self.arrival);
    }
}

/// Cancels a render whose named lane has a newer request ([`Ticket::canceller`]).
pub struct Superseded {
    named: bool,
    arrival: u64,
    newest: watch::Receiver<u64>,
}

impl illume::Progress for Superseded {
    fn start(&self, _: u64) {}
    fn advance(&self, _: u64) {}
    fn cancelled(&self) -> bool {
        self.named && *self.newest.borrow() != self.arrival
    }
}

/// A waiting place outside the lanes (explain), given back when dropped.
struct Place<'a>(&'a Lanes);

impl Drop for Place<'_> {
    fn drop(&mut self) {
        self.0.lock().waiting -= 1;
    }
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes::new(MAX_WAITING)
    }
}

impl Lanes {
    /// Lanes that let at most `max_waiting` requests (at least 1) wait.
    pub fn new(max_waiting: usize) -> Lanes {
        Lanes {
            permit: Arc::new(Semaphore::new(1)),
            state: Mutex::new(State {
                lanes: HashMap::new(),
                waiting: 0,
                next: 0,
            }),
            max_waiting: max_waiting.max(1),
        }
    }

    /// How many requests may wait for the render permit.
    pub fn max_waiting(&self) -> usize {
        self.max_waiting
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Registers a render request in the lane of `client` (`""`: the shared
    /// lane, where `generation` is ignored). It takes the place of the
    /// lane's waiting request, if any, or a free waiting place.
    pub fn enter(&self, client: &str, generation: u64) -> Result<Ticket<'_>, Refused> {
        let mut guard = self.lock();
        let state = &mut *guard;
        let arrival = state.next;
        state.next += 1;
        if !state.lanes.contains_key(client) && state.lanes.len() >= MAX_CLIENTS {
            let oldest = state
                .lanes
                .iter()
                .filter(|(_, l)| l.waiting.is_none())
                .min_by_key(|(_, l)| l.seen)
                .map(|(k, _)| k.clone());
            if let Some(oldest) = oldest {
                state.lanes.remove(&oldest);
            }
        }
        let lane = state
            .lanes
            .entry(client.to_string())
            .or_insert_with(|| Lane {
                newest: watch::channel(u64::MAX).0,
                generation: 0,
                waiting: None,
                seen: Instant::now(),
            });
        lane.seen = Instant::now();
        if !client.is_empty() && generation < lane.generation {
            return Err(Refused::Superseded);
        }
        if lane.waiting.is_none() {
            if state.waiting >= self.max_waiting {
                return Err(Refused::Full);
            }
            state.waiting += 1;
        }
        lane.waiting = Some(arrival);
        lane.generation = lane.generation.max(generation);
        lane.newest.send_replace(arrival);
        let mut newest = lane.newest.subscribe();
        newest.borrow_and_update();
        Ok(Ticket {
            lanes: self,
            lane: client.to_string(),
            arrival,
            newest,
        })
    }

    /// Gives up the waiting place of request `arrival` of `lane`: `false` if
    /// it was no longer that request's (a newer one took it).
    fn leave(&self, lane: &str, arrival: u64) -> bool {
        let mut state = self.lock();
        let Some(l) = state.lanes.get_mut(lane) else {
            return false;
        };
        if l.waiting != Some(arrival) {
            return false;
        }
        l.waiting = None;
        state.waiting -= 1;
        true
    }

    /// The permit for work that is not a render (explain): it takes a
    /// waiting place like a render, and waits its turn.
    pub async fn wait_any(&self) -> Result<OwnedSemaphorePermit, Refused> {
        let place = {
            let mut state = self.lock();
            if state.waiting >= self.max_waiting {
                return Err(Refused::Full);
            }
            state.waiting += 1;
            Place(self)
        };
        let permit = self.permit.clone().acquire_owned().await;
        drop(place);
        permit.map_err(|_| Refused::Full)
    }

    /// How many requests wait for the permit now.
    #[cfg(test)]
    fn waiting(&self) -> usize {
        self.lock().waiting
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A running render of a named lane is cancelled once a newer request of
    /// that lane arrives (and then renders the rest of nothing); one of the
    /// shared lane, whose results are all kept, never is.
    #[tokio::test]
    async fn a_newer_request_cancels_a_running_render() {
        use illume::Progress;
        let lanes = Lanes::default();
        let mut first = lanes.enter("a", 1).unwrap();
        let permit = first.wait().await.unwrap();
        let cancel = first.canceller();
        let shared = lanes.enter("", 1).unwrap().canceller();
        assert!(!cancel.cancelled());
        drop(permit);
        let _second = lanes.enter("a", 2).unwrap();
        let _third = lanes.enter("", 2).unwrap();
        assert!(cancel.cancelled(), "superseded while it renders");
        assert!(!shared.cancelled(), "the shared lane keeps every result");
        // What the render does with it: stops, and `try_render` says so.
        let scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
        assert!(matches!(
            illume::try_render(&scene, &cancel),
            Err(illume::RenderError::Cancelled)
        ));
    }

    #[tokio::test]
    async fn a_newer_request_supersedes_a_waiting_one() {
        let lanes = Arc::new(Lanes::default());
        let busy = lanes.wait_any().await.unwrap();
        let l = lanes.clone();
        let (entered, entered_rx) = tokio::sync::oneshot::channel();
        let waiting = tokio::spawn(async move {
            let mut first = l.enter("a", 1).unwrap();
            entered.send(()).unwrap();
            first.wait().await.err()
        });
        entered_rx.await.unwrap();
        let mut second = lanes.enter("a", 2).unwrap();
        assert_eq!(
            waiting.await.unwrap(),
            Some(Refused::Superseded),
            "the older request gave up"
        );
        assert_eq!(
            lanes.enter("a", 1).err(),
            Some(Refused::Superseded),
            "an old generation is refused"
        );
        // Another client is not affected.
        let other = lanes.enter("b", 1).unwrap();
        assert!(!other.is_stale());
        assert_eq!(lanes.waiting(), 2, "one waiting place per lane");
        drop(other);
        drop(busy);
        assert!(second.wait().await.is_ok());
        assert_eq!(lanes.waiting(), 0);
    }

    #[tokio::test]
    async fn the_shared_lane_keeps_the_newest_and_ignores_generations() {
        let lanes = Lanes::default();
        let busy = lanes.wait_any().await.unwrap();
        let first = lanes.enter("", 7).unwrap();
        let mut second = lanes.enter("", 0).unwrap();
        assert!(first.is_stale(), "arrival order, not the generation");
        assert!(!second.is_stale());
        assert_eq!(lanes.waiting(), 1);
        drop(first);
        assert_eq!(lanes.waiting(), 1, "the superseded one held no place");
        drop(busy);
        let permit = second.wait().await.unwrap();
        let third = lanes.enter("", 0).unwrap();
        assert!(
            second.is_stale() && !second.drops_result(),
            "a started render is answered"
        );
        drop((permit, third));
        assert_eq!(lanes.waiting(), 0);
    }

    #[tokio::test]
    async fn waiting_is_bounded() {
        let lanes = Lanes::new(3);
        let busy = lanes.wait_any().await.unwrap();
        let tickets: Vec<_> = ["a", "b", "c"]
            .iter()
            .map(|c| lanes.enter(c, 1).unwrap())
            .collect();
        assert_eq!(lanes.enter("d", 1).err(), Some(Refused::Full));
        assert_eq!(lanes.enter("", 1).err(), Some(Refused::Full));
        assert_eq!(lanes.wait_any().await.err(), Some(Refused::Full));
        // A lane's newer request takes its older one's place.
        let newer = lanes.enter("a", 2).unwrap();
        assert!(tickets[0].is_stale());
        assert_eq!(lanes.waiting(), 3);
        // A refused request superseded nothing.
        assert!(!tickets[1].is_stale());
        drop(tickets);
        assert_eq!(lanes.waiting(), 1);
        let more = lanes.enter("d", 1).unwrap();
        assert_eq!(lanes.waiting(), 2);
        drop((newer, more, busy));
        assert_eq!(lanes.waiting(), 0);
    }

    #[tokio::test]
    async fn a_dropped_wait_gives_its_place_back() {
        let lanes = Arc::new(Lanes::new(1));
        let busy = lanes.wait_any().await.unwrap();
        let l = lanes.clone();
        let explain = tokio::spawn(async move { l.wait_any().await.is_ok() });
        while lanes.waiting() == 0 {
            tokio::task::yield_now().await;
        }
        explain.abort();
        let _ = explain.await;
        assert_eq!(lanes.waiting(), 0);
        let l = lanes.clone();
        let render = tokio::spawn(async move {
            let mut t = l.enter("x", 1).unwrap();
            t.wait().await.is_ok()
        });
        while lanes.waiting() == 0 {
            tokio::task::yield_now().await;
        }
        render.abort();
        let _ = render.await;
        assert_eq!(lanes.waiting(), 0);
        drop(busy);
        assert!(lanes.wait_any().await.is_ok());
    }
}
