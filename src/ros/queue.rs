//! The bounded hand-over from the executor to the worker: pushing never blocks, and when the
//! queue is full the oldest item is dropped (latest wins), counted for diagnostics.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Duration;

pub struct LatestQueue<T> {
    state: Mutex<State<T>>,
    ready: Condvar,
    capacity: usize,
}

struct State<T> {
    items: VecDeque<T>,
    dropped: u64,
    closed: bool,
}

impl<T> LatestQueue<T> {
    /// A queue holding at most `capacity` items (at least 1).
    pub fn new(capacity: usize) -> Self {
        let state = State { items: VecDeque::new(), dropped: 0, closed: false };
        Self { state: Mutex::new(state), ready: Condvar::new(), capacity: capacity.max(1) }
    }

    fn lock(&self) -> MutexGuard<'_, State<T>> {
        // A panic while holding the lock cannot leave the queue inconsistent (each operation
        // is one VecDeque call), so a poisoned lock is still usable.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Adds an item; returns the item dropped to make room, if any.
    pub fn push(&self, item: T) -> Option<T> {
        let mut s = self.lock();
        let dropped = if s.items.len() >= self.capacity {
            s.dropped += 1;
            s.items.pop_front()
        } else {
            None
        };
        s.items.push_back(item);
        drop(s);
        self.ready.notify_one();
        dropped
    }

    /// Waits up to `timeout` for an item. `None` on timeout or when closed and empty.
    pub fn pop_timeout(&self, timeout: Duration) -> Option<T> {
        let mut s = self.lock();
        if s.items.is_empty() && !s.closed {
            s = self
                .ready
                .wait_timeout_while(s, timeout, |s| s.items.is_empty() && !s.closed)
                .map(|r| r.0)
                .unwrap_or_else(|p| p.into_inner().0);
        }
        s.items.pop_front()
    }

    /// Wakes the worker for good: pops return what is left, then `None`.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    pub fn is_closed(&self) -> bool {
        self.lock().closed
    }

    /// Items dropped because the queue was full, since creation.
    pub fn dropped(&self) -> u64 {
        self.lock().dropped
    }

    pub fn len(&self) -> usize {
        self.lock().items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn latest_wins_and_drops_are_counted() {
        let q = LatestQueue::new(2);
        assert_eq!(q.push(1), None);
        assert_eq!(q.push(2), None);
        assert_eq!(q.push(3), Some(1));
        assert_eq!(q.push(4), Some(2));
        assert_eq!(q.dropped(), 2);
        assert_eq!(q.pop_timeout(Duration::ZERO), Some(3));
        assert_eq!(q.pop_timeout(Duration::ZERO), Some(4));
        assert_eq!(q.pop_timeout(Duration::from_millis(1)), None);
    }

    #[test]
    fn a_waiting_worker_wakes_on_push_and_on_close() {
        let q = Arc::new(LatestQueue::new(1));
        let worker = {
            let q = Arc::clone(&q);
            std::thread::spawn(move || {
                let mut got = Vec::new();
                while !q.is_closed() || !q.is_empty() {
                    if let Some(x) = q.pop_timeout(Duration::from_secs(10)) {
                        got.push(x);
                    }
                }
                got
            })
        };
        q.push(7);
        while !q.is_empty() {
            std::thread::yield_now();
        }
        q.close();
        assert_eq!(worker.join().expect("worker"), vec![7]);
    }
}
