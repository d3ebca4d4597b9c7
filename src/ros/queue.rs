//! The bounded hand-over from the executor to the worker: pushing never blocks, and when the
//! queue is full one item is dropped, as the [`QueuePolicy`] says, and counted for diagnostics.
//! Memory is bounded by the capacity whatever the arrival rate.

use crate::core::config::QueuePolicy;
use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Duration;

pub struct BoundedQueue<T> {
    state: Mutex<State<T>>,
    ready: Condvar,
    capacity: usize,
    policy: QueuePolicy,
}

struct State<T> {
    items: VecDeque<T>,
    dropped: u64,
    closed: bool,
}

impl<T> BoundedQueue<T> {
    /// A queue holding at most `capacity` items (at least 1); when full, `policy` decides
    /// which item is dropped.
    pub fn new(capacity: usize, policy: QueuePolicy) -> Self {
        let state = State { items: VecDeque::new(), dropped: 0, closed: false };
        Self { state: Mutex::new(state), ready: Condvar::new(), capacity: capacity.max(1), policy }
    }

    fn lock(&self) -> MutexGuard<'_, State<T>> {
        // A panic while holding the lock cannot leave the queue inconsistent (each operation
        // is one VecDeque call), so a poisoned lock is still usable.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Adds an item; returns the item dropped to make room, if any: the oldest waiting one
    /// (`Latest`) or `item` itself (`Oldest`).
    pub fn push(&self, item: T) -> Option<T> {
        let mut s = self.lock();
        if s.items.len() >= self.capacity {
            s.dropped += 1;
            match self.policy {
                QueuePolicy::Latest => {
                    let oldest = s.items.pop_front();
                    s.items.push_back(item);
                    drop(s);
                    self.ready.notify_one();
                    oldest
                }
                QueuePolicy::Oldest => Some(item),
            }
        } else {
            s.items.push_back(item);
            drop(s);
            self.ready.notify_one();
            None
        }
    }

    /// Why [`Self::push`] dropped an item, for the log.
    pub fn drop_reason(&self) -> &'static str {
        match self.policy {
            QueuePolicy::Latest => "for a newer one (worker.queue_policy: latest)",
            QueuePolicy::Oldest => "older scans are waiting (worker.queue_policy: oldest)",
        }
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

    fn drain(q: &BoundedQueue<i32>) -> Vec<i32> {
        std::iter::from_fn(|| q.pop_timeout(Duration::ZERO)).collect()
    }

    #[test]
    fn latest_policy_drops_the_oldest_waiting_item() {
        let q = BoundedQueue::new(2, QueuePolicy::Latest);
        assert_eq!(q.push(1), None);
        assert_eq!(q.push(2), None);
        assert_eq!(q.push(3), Some(1));
        assert_eq!(q.push(4), Some(2));
        assert_eq!(q.dropped(), 2);
        assert_eq!(drain(&q), vec![3, 4]);
        assert_eq!(q.pop_timeout(Duration::from_millis(1)), None);
    }

    #[test]
    fn oldest_policy_drops_the_new_item() {
        let q = BoundedQueue::new(2, QueuePolicy::Oldest);
        assert_eq!(q.push(1), None);
        assert_eq!(q.push(2), None);
        assert_eq!(q.push(3), Some(3));
        assert_eq!(q.push(4), Some(4));
        assert_eq!(q.dropped(), 2);
        assert_eq!(drain(&q), vec![1, 2]);
        // Room again: the next one is kept.
        assert_eq!(q.push(5), None);
        assert_eq!(drain(&q), vec![5]);
    }

    #[test]
    fn a_flood_never_holds_more_than_the_capacity() {
        for policy in [QueuePolicy::Latest, QueuePolicy::Oldest] {
            let q = BoundedQueue::new(3, policy);
            for i in 0..1000 {
                q.push(i);
                assert!(q.len() <= 3, "{policy:?}");
            }
            assert_eq!(q.dropped(), 997, "{policy:?}");
            let kept = drain(&q);
            let want = match policy {
                QueuePolicy::Latest => vec![997, 998, 999],
                QueuePolicy::Oldest => vec![0, 1, 2],
            };
            assert_eq!(kept, want, "{policy:?}");
        }
    }

    #[test]
    fn a_waiting_worker_wakes_on_push_and_on_close() {
        let q = Arc::new(BoundedQueue::new(1, QueuePolicy::Latest));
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
