//! Who renders next: one render at a time on a blocking thread, and per
//! client a generation counter so that a newer request supersedes an older
//! one.
//!
//! A request waits for the render permit only while it is its client's
//! newest; when a newer one arrives it gives up at once. So each client has
//! at most one render running and one waiting, and the server holds no
//! queue: a result that is stale by the time it is done is dropped.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};

/// The most clients remembered; the one heard from longest ago is forgotten.
pub const MAX_CLIENTS: usize = 64;

/// The render permit and the clients' newest generations.
pub struct Lanes {
    permit: Arc<Semaphore>,
    clients: Mutex<HashMap<String, Lane>>,
}

struct Lane {
    newest: watch::Sender<u64>,
    seen: Instant,
}

/// A client's claim on its lane.
pub struct Ticket {
    newest: watch::Receiver<u64>,
    generation: u64,
}

impl Ticket {
    /// Whether a newer request of the same client has arrived.
    pub fn is_stale(&self) -> bool {
        *self.newest.borrow() > self.generation
    }
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes {
            permit: Arc::new(Semaphore::new(1)),
            clients: Mutex::new(HashMap::new()),
        }
    }
}

impl Lanes {
    /// Registers request `generation` of `client`: `None` if a newer one has
    /// been seen already.
    pub fn enter(&self, client: &str, generation: u64) -> Option<Ticket> {
        let mut clients = self.clients.lock().unwrap_or_else(|e| e.into_inner());
        if !clients.contains_key(client) && clients.len() >= MAX_CLIENTS {
            let oldest = clients
                .iter()
                .min_by_key(|(_, l)| l.seen)
                .map(|(k, _)| k.clone());
            if let Some(oldest) = oldest {
                clients.remove(&oldest);
            }
        }
        let lane = clients.entry(client.to_string()).or_insert_with(|| Lane {
            newest: watch::channel(0).0,
            seen: Instant::now(),
        });
        lane.seen = Instant::now();
        if *lane.newest.borrow() > generation {
            return None;
        }
        lane.newest.send_replace(generation);
        let mut newest = lane.newest.subscribe();
        newest.borrow_and_update();
        Some(Ticket { newest, generation })
    }

    /// Waits for the render permit; `None` as soon as the ticket is superseded.
    pub async fn wait(&self, ticket: &mut Ticket) -> Option<OwnedSemaphorePermit> {
        loop {
            if ticket.is_stale() {
                return None;
            }
            tokio::select! {
                permit = self.permit.clone().acquire_owned() => {
                    let permit = permit.ok()?;
                    return (!ticket.is_stale()).then_some(permit);
                }
                changed = ticket.newest.changed() => {
                    if changed.is_err() {
                        // The lane was forgotten: render anyway, once.
                        return self.permit.clone().acquire_owned().await.ok();
                    }
                }
            }
        }
    }

    /// The permit for work that is not a client's render (explain, plots,
    /// a saved image): it waits its turn like any render.
    pub async fn wait_any(&self) -> Option<OwnedSemaphorePermit> {
        self.permit.clone().acquire_owned().await.ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_newer_request_supersedes_a_waiting_one() {
        let lanes = Arc::new(Lanes::default());
        let busy = lanes.wait_any().await.unwrap();
        let mut first = lanes.enter("a", 1).unwrap();
        let l = lanes.clone();
        let waiting = tokio::spawn(async move { l.wait(&mut first).await.is_some() });
        tokio::task::yield_now().await;
        let mut second = lanes.enter("a", 2).unwrap();
        assert!(!waiting.await.unwrap(), "the older request gave up");
        assert!(
            lanes.enter("a", 1).is_none(),
            "an old generation is refused"
        );
        // Another client is not affected.
        let other = lanes.enter("b", 1).unwrap();
        assert!(!other.is_stale());
        drop(busy);
        assert!(lanes.wait(&mut second).await.is_some());
    }
}
