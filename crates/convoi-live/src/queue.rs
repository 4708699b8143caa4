//! A viewer's outgoing message data: a queue bounded in bytes that drops its
//! oldest messages to make room for a new one, and counts what it dropped.

use std::collections::VecDeque;

use bytes::Bytes;

/// Bytes a `Message Data` frame adds to the payload: opcode (1), subscription
/// id (4), log time (8).
pub(crate) const MESSAGE_DATA_HEADER: usize = 13;

/// One message waiting for a viewer.
#[derive(Debug, Clone)]
pub(crate) struct Queued {
    /// The viewer's subscription id for the channel.
    pub subscription_id: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// The message, shared with every other viewer it is queued for.
    pub payload: Bytes,
}

impl Queued {
    /// What this message counts against a viewer's budget: its frame size
    /// (payload plus header), whether or not the payload is shared.
    pub fn cost(&self) -> usize {
        self.payload.len() + MESSAGE_DATA_HEADER
    }
}

/// What a queue has done since it was made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct QueueCounts {
    /// Messages offered to the queue.
    pub offered: u64,
    /// Messages taken out to be written to the socket.
    pub taken: u64,
    /// Messages dropped: the oldest, pushed out by newer ones, and any
    /// message that alone exceeds the budget.
    pub dropped_messages: u64,
    /// Their bytes (as [`Queued::cost`] counts them).
    pub dropped_bytes: u64,
    /// The most bytes the queue ever held.
    pub peak_bytes: usize,
}

/// Message data bounded in bytes, dropping the oldest when full.
#[derive(Debug)]
pub(crate) struct ByteQueue {
    items: VecDeque<Queued>,
    bytes: usize,
    budget: usize,
    counts: QueueCounts,
}

impl ByteQueue {
    /// An empty queue that holds at most `budget` bytes.
    pub fn new(budget: usize) -> Self {
        ByteQueue {
            items: VecDeque::new(),
            bytes: 0,
            budget,
            counts: QueueCounts::default(),
        }
    }

    /// Queues `message`, first dropping the oldest messages until it fits.
    /// A message larger than the whole budget is dropped itself (and the
    /// queue is left as it was). Returns whether the message was queued.
    pub fn push(&mut self, message: Queued) -> bool {
        self.counts.offered += 1;
        let cost = message.cost();
        if cost > self.budget {
            self.count_drop(cost);
            return false;
        }
        while self.bytes + cost > self.budget {
            let Some(oldest) = self.items.pop_front() else {
                break;
            };
            self.bytes -= oldest.cost();
            self.count_drop(oldest.cost());
        }
        self.bytes += cost;
        self.counts.peak_bytes = self.counts.peak_bytes.max(self.bytes);
        self.items.push_back(message);
        true
    }

    /// The oldest message, taken out of the queue.
    pub fn pop(&mut self) -> Option<Queued> {
        let message = self.items.pop_front()?;
        self.bytes -= message.cost();
        self.counts.taken += 1;
        Some(message)
    }

    /// Forgets the messages of a subscription the viewer ended (not counted
    /// as dropped: it asked not to get them).
    pub fn forget_subscription(&mut self, subscription_id: u32) {
        let before = self.bytes;
        self.items.retain(|m| m.subscription_id != subscription_id);
        self.bytes = self.items.iter().map(Queued::cost).sum();
        debug_assert!(self.bytes <= before);
    }

    /// Empties the queue, counting nothing as dropped (the viewer went).
    pub fn clear(&mut self) {
        self.items.clear();
        self.bytes = 0;
    }

    /// Messages queued now.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Bytes queued now (as [`Queued::cost`] counts them).
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// What the queue has done so far.
    pub fn counts(&self) -> QueueCounts {
        self.counts
    }

    fn count_drop(&mut self, cost: usize) {
        self.counts.dropped_messages += 1;
        self.counts.dropped_bytes += cost as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(n: u64, payload_bytes: usize) -> Queued {
        Queued {
            subscription_id: 1,
            log_time: n,
            payload: Bytes::from(vec![0u8; payload_bytes]),
        }
    }

    #[test]
    fn drops_the_oldest_to_stay_within_the_budget() {
        // Room for three 100-byte frames (87 payload + 13 header).
        let mut q = ByteQueue::new(300);
        for n in 0..10 {
            assert!(q.push(message(n, 87)));
            assert!(q.bytes() <= 300);
        }
        assert_eq!((q.len(), q.bytes()), (3, 300));
        let counts = q.counts();
        assert_eq!(counts.offered, 10);
        assert_eq!(counts.dropped_messages, 7);
        assert_eq!(counts.dropped_bytes, 700);
        assert_eq!(counts.peak_bytes, 300);
        let kept: Vec<u64> = std::iter::from_fn(|| q.pop()).map(|m| m.log_time).collect();
        assert_eq!(kept, vec![7, 8, 9], "the newest are kept, in order");
        assert_eq!((q.len(), q.bytes(), q.counts().taken), (0, 0, 3));
    }

    #[test]
    fn an_ended_subscription_takes_its_queued_messages_with_it() {
        let mut q = ByteQueue::new(1000);
        for (n, subscription_id) in [(1, 1), (2, 2), (3, 1)] {
            q.push(Queued {
                subscription_id,
                ..message(n, 87)
            });
        }
        q.forget_subscription(1);
        assert_eq!(
            (q.len(), q.bytes(), q.counts().dropped_messages),
            (1, 100, 0)
        );
        assert_eq!(q.pop().map(|m| m.log_time), Some(2));
    }

    #[test]
    fn a_message_larger_than_the_budget_is_dropped_and_the_queue_kept() {
        let mut q = ByteQueue::new(300);
        assert!(q.push(message(1, 100)));
        assert!(!q.push(message(2, 300 - MESSAGE_DATA_HEADER + 1)));
        assert_eq!((q.len(), q.bytes()), (1, 113));
        assert_eq!(q.counts().dropped_messages, 1);
        assert_eq!(q.counts().dropped_bytes, 301);
        // Exactly the budget fits, pushing out the rest.
        assert!(q.push(message(3, 300 - MESSAGE_DATA_HEADER)));
        assert_eq!((q.len(), q.bytes()), (1, 300));
        assert_eq!(q.pop().map(|m| m.log_time), Some(3));
    }
}
