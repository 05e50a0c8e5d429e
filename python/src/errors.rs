//! Errors as `illume.Error`'s family (defined in Python, `illume/_errors.py`):
//! `InputError` for what the user gave, `ResourceError` for memory and files
//! that cannot be written, each with `.file`, `.line`, `.fix`, `.kind`.

use illume::io::{ErrorKind, FileError, OutputError};
use pyo3::prelude::*;

/// Which class of `illume._errors` to raise.
#[derive(Clone, Copy)]
pub enum Class {
    Input,
    Resource,
}

/// An error to raise, built before the GIL is held again.
pub struct Raise {
    pub class: Class,
    pub message: String,
    pub file: Option<String>,
    pub line: Option<usize>,
    pub fix: Option<String>,
    pub kind: Option<&'static str>,
    pub key: Option<String>,
}

impl Raise {
    pub fn input(message: impl Into<String>, fix: impl Into<String>) -> Raise {
        let fix = fix.into();
        Raise {
            class: Class::Input,
            message: message.into(),
            file: None,
            line: None,
            fix: (!fix.is_empty()).then_some(fix),
            kind: None,
            key: None,
        }
    }

    pub fn resource(message: impl Into<String>, fix: impl Into<String>) -> Raise {
        Raise {
            class: Class::Resource,
            ..Raise::input(message, fix)
        }
    }

    pub fn key(mut self, key: impl Into<String>) -> Raise {
        self.key = Some(key.into());
        self
    }

    /// A scene, mesh or samples file's error; `file` and `line` only where
    /// they name a file the user has (not the document's generated text).
    pub fn file(e: &FileError, located: bool) -> Raise {
        Raise {
            class: match e.kind {
                ErrorKind::Memory => Class::Resource,
                _ => Class::Input,
            },
            message: e.message.clone(),
            file: located.then(|| e.path.display().to_string()),
            line: if located { e.line } else { None },
            fix: (!e.fix.is_empty()).then(|| e.fix.clone()),
            kind: Some(e.kind.name()),
            key: None,
        }
    }

    pub fn output(e: &OutputError) -> Raise {
        Raise {
            file: Some(e.path.display().to_string()),
            kind: Some("output"),
            ..Raise::resource(e.message(), e.fix())
        }
    }
}

impl From<Raise> for PyErr {
    fn from(r: Raise) -> PyErr {
        Python::attach(|py| {
            let module = match py.import("illume._errors") {
                Ok(m) => m,
                Err(e) => return e,
            };
            let name = match r.class {
                Class::Input => "InputError",
                Class::Resource => "ResourceError",
            };
            let made = module
                .getattr(name)
                .and_then(|class| class.call1((r.message, r.file, r.line, r.fix, r.kind, r.key)));
            match made {
                Ok(instance) => PyErr::from_value(instance),
                Err(e) => e,
            }
        })
    }
}
