//! The latest-value mailbox from the control thread to the publisher: the
//! newest value always wins (a slow reader skips old ones, never the newest),
//! writing is wait-free and allocation-free (a triple buffer), and the
//! reader is woken with an unpark — a futex wake, no lock, no allocation.

use std::thread::Thread;
use std::time::Duration;

/// The writing end (the control thread's).
pub struct MailboxWriter<T: Send> {
    input: triple_buffer::Input<T>,
    reader: Option<Thread>,
}

/// The reading end.
pub struct MailboxReader<T: Send> {
    output: triple_buffer::Output<T>,
}

impl<T: Send> std::fmt::Debug for MailboxWriter<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MailboxWriter").finish_non_exhaustive()
    }
}

impl<T: Send> std::fmt::Debug for MailboxReader<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MailboxReader").finish_non_exhaustive()
    }
}

/// A mailbox holding `initial`.
pub fn mailbox<T: Clone + Send>(initial: T) -> (MailboxWriter<T>, MailboxReader<T>) {
    let (input, output) = triple_buffer::triple_buffer(&initial);
    (
        MailboxWriter {
            input,
            reader: None,
        },
        MailboxReader { output },
    )
}

impl<T: Send> MailboxWriter<T> {
    /// Wakes `reader` (a thread parked in [`MailboxReader::wait`]) after each write.
    pub fn wake(&mut self, reader: Thread) {
        self.reader = Some(reader);
    }

    /// Replaces the value (the previous one, if unread, is superseded).
    pub fn write(&mut self, value: T) {
        self.input.write(value);
        if let Some(r) = &self.reader {
            r.unpark();
        }
    }
}

impl<T: Send> MailboxReader<T> {
    /// The newest value if it was not read yet.
    pub fn take(&mut self) -> Option<&T> {
        if self.output.update() {
            Some(self.output.output_buffer())
        } else {
            None
        }
    }

    /// Waits (parked, at most `timeout`) for a value not read yet. Call from
    /// the thread the writer wakes.
    pub fn wait(&mut self, timeout: Duration) -> Option<&T> {
        if !self.output.updated() {
            std::thread::park_timeout(timeout);
        }
        self.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_wins_and_old_values_are_skipped() {
        let (mut w, mut r) = mailbox(0u32);
        assert_eq!(r.take(), None);
        for i in 1..=5 {
            w.write(i);
        }
        assert_eq!(r.take(), Some(&5));
        assert_eq!(r.take(), None);
        w.write(6);
        assert_eq!(r.take(), Some(&6));
    }

    #[test]
    fn the_reader_is_woken() {
        let (mut w, mut r) = mailbox(0u64);
        let (tx, rx) = std::sync::mpsc::channel();
        let reader = std::thread::spawn(move || {
            let deadline = std::time::Instant::now() + Duration::from_secs(5);
            while std::time::Instant::now() < deadline {
                if let Some(&v) = r.wait(Duration::from_secs(1))
                    && v == 42
                {
                    let _ = tx.send(v);
                    return;
                }
            }
        });
        w.wake(reader.thread().clone());
        w.write(42);
        assert_eq!(rx.recv_timeout(Duration::from_secs(5)), Ok(42));
        reader.join().unwrap();
    }
}
