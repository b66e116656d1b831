//! The planning queue: at most `plan_workers` jobs plan at once (default: the machine's cores),
//! the others wait `queued`, first come first served, their place shown on their record
//! (`queue_position`, 1 = next). A job's `plan_time_limit_s` starts when it leaves the queue, so a
//! batch submitted at once plans one slot at a time instead of every job at once sharing the cores.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use tokio::sync::Notify;

use super::jobs::Jobs;

/// The default number of planning workers: the cores this process may use.
pub(super) fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[derive(Debug, Default)]
struct State {
    /// Jobs planning now.
    running: usize,
    /// Jobs waiting, first in line first.
    waiting: VecDeque<String>,
}

/// The planning slots and the jobs waiting for one.
#[derive(Debug)]
pub(crate) struct PlanQueue {
    workers: usize,
    state: Mutex<State>,
    /// Told when a slot frees or the line changes.
    changed: Notify,
}

impl Ticket {
    /// Waits for the slot, first in line first; the job's place stays on its record meanwhile
    /// (cleared once it has the slot). Cancel-safe: a wait dropped leaves the line.
    pub(crate) async fn slot(mut self) -> Slot {
        let queue = self.queue.clone();
        loop {
            let notified = queue.changed.notified();
            tokio::pin!(notified);
            // Registered before the look, so a slot freed in between still wakes this wait.
            notified.as_mut().enable();
            {
                let mut st = queue.lock();
                if st.running < queue.workers
                    && st.waiting.front().map(String::as_str) == Some(self.id.as_str())
                {
                    st.waiting.pop_front();
                    st.running += 1;
                    self.served = true;
                    renumber(&st, &self.jobs, 0);
                    drop(st);
                    self.jobs.update(&self.id, |r| r.queue_position = None);
                    // The next in line may have a free slot too.
                    queue.changed.notify_waiters();
                    return Slot {
                        queue: queue.clone(),
                    };
                }
            }
            notified.await;
        }
    }
}

/// A planning slot, held until dropped (move it to the thread that plans, so that a planner given
/// up on still counts until it really stops).
#[derive(Debug)]
pub(crate) struct Slot {
    queue: Arc<PlanQueue>,
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.queue.lock().running -= 1;
        self.queue.changed.notify_waiters();
    }
}

/// A job's place in line, taken when it is submitted ([`PlanQueue::enter`]), so that jobs plan in
/// the order they were submitted whatever order their tasks start in; it leaves the line when
/// dropped before it got its slot (the wait was cancelled).
pub(crate) struct Ticket {
    queue: Arc<PlanQueue>,
    jobs: Arc<Jobs>,
    id: String,
    /// Whether the slot was taken (then the job is no longer in line).
    served: bool,
}

impl Drop for Ticket {
    fn drop(&mut self) {
        if self.served {
            return;
        }
        let mut st = self.queue.lock();
        if let Some(i) = st.waiting.iter().position(|j| *j == self.id) {
            st.waiting.remove(i);
            renumber(&st, &self.jobs, i);
            drop(st);
            self.queue.changed.notify_waiters();
        }
    }
}

/// Writes the places of the jobs from `from` on in line on their records.
fn renumber(st: &State, jobs: &Jobs, from: usize) {
    for (i, id) in st.waiting.iter().enumerate().skip(from) {
        jobs.update(id, |r| r.queue_position = Some(i + 1));
    }
}

impl PlanQueue {
    /// A queue with `workers` slots (at least 1).
    pub(crate) fn new(workers: usize) -> Arc<PlanQueue> {
        Arc::new(PlanQueue {
            workers: workers.max(1),
            state: Mutex::new(State::default()),
            changed: Notify::new(),
        })
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Puts job `id` at the end of the line, its place on its record (see [`Ticket::slot`]).
    pub(crate) fn enter(self: &Arc<Self>, jobs: &Arc<Jobs>, id: &str) -> Ticket {
        let mut st = self.lock();
        st.waiting.push_back(id.to_string());
        let place = st.waiting.len();
        jobs.update(id, |r| r.queue_position = Some(place));
        Ticket {
            queue: self.clone(),
            jobs: jobs.clone(),
            id: id.to_string(),
            served: false,
        }
    }

    /// [`PlanQueue::enter`] and [`Ticket::slot`] at once.
    #[cfg(test)]
    async fn slot(self: &Arc<Self>, jobs: &Arc<Jobs>, id: &str) -> Slot {
        self.enter(jobs, id).slot().await
    }

    /// Jobs planning now and jobs waiting.
    #[cfg(test)]
    fn load(&self) -> (usize, usize) {
        let st = self.lock();
        (st.running, st.waiting.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::jobs::JobSource;
    use std::time::Duration;

    fn job(jobs: &Jobs) -> String {
        jobs.create("m".into(), "v".into(), JobSource::Api).id
    }

    fn place(jobs: &Jobs, id: &str) -> Option<usize> {
        jobs.get(id).unwrap().queue_position
    }

    #[tokio::test]
    async fn at_most_the_workers_plan_and_the_others_wait_in_order_with_their_place() {
        let dir = tempfile::tempdir().unwrap();
        let jobs = Arc::new(Jobs::open(dir.path()).unwrap());
        let q = PlanQueue::new(2);
        let ids: Vec<String> = (0..5).map(|_| job(&jobs)).collect();
        let (a, b) = (q.slot(&jobs, &ids[0]).await, q.slot(&jobs, &ids[1]).await);
        assert_eq!(place(&jobs, &ids[0]), None, "planning: no place");
        let mut waits = Vec::new();
        for id in &ids[2..] {
            let (q2, jobs, id) = (q.clone(), jobs.clone(), id.clone());
            waits.push(tokio::spawn(async move { q2.slot(&jobs, &id).await }));
            // In submission order: each in line before the next comes.
            for _ in 0..1000 {
                if q_waiting(&q) == waits.len() {
                    break;
                }
                tokio::task::yield_now().await;
            }
            assert_eq!(q_waiting(&q), waits.len(), "two slots: the others wait");
        }
        assert_eq!(q.load(), (2, 3), "two slots: the third job waits");
        assert_eq!(
            ids[2..].iter().map(|i| place(&jobs, i)).collect::<Vec<_>>(),
            [Some(1), Some(2), Some(3)]
        );
        // A wait given up (the shutdown) leaves the line; the ones behind move up.
        let third = waits.remove(1);
        third.abort();
        let _ = third.await;
        assert_eq!(q.load(), (2, 2));
        assert_eq!(place(&jobs, &ids[4]), Some(2));
        drop(a);
        let c = tokio::time::timeout(Duration::from_secs(5), waits.remove(0))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(place(&jobs, &ids[2]), None);
        assert_eq!(place(&jobs, &ids[4]), Some(1));
        assert_eq!(q.load(), (2, 1));
        drop((b, c));
        let e = tokio::time::timeout(Duration::from_secs(5), waits.remove(0))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(q.load(), (1, 0));
        drop(e);
        assert_eq!(q.load(), (0, 0));
    }

    fn q_waiting(q: &PlanQueue) -> usize {
        q.load().1
    }

    #[tokio::test]
    async fn the_line_is_the_order_jobs_entered_it_not_the_order_they_start_waiting() {
        let dir = tempfile::tempdir().unwrap();
        let jobs = Arc::new(Jobs::open(dir.path()).unwrap());
        let q = PlanQueue::new(1);
        let ids: Vec<String> = (0..3).map(|_| job(&jobs)).collect();
        let busy = q.slot(&jobs, &ids[0]).await;
        // Submitted in order 1, 2; the task of 2 starts waiting before the task of 1.
        let (first, second) = (q.enter(&jobs, &ids[1]), q.enter(&jobs, &ids[2]));
        assert_eq!(
            (place(&jobs, &ids[1]), place(&jobs, &ids[2])),
            (Some(1), Some(2))
        );
        let second = tokio::spawn(second.slot());
        tokio::task::yield_now().await;
        let first = tokio::spawn(first.slot());
        tokio::task::yield_now().await;
        drop(busy);
        let slot = tokio::time::timeout(Duration::from_secs(5), first)
            .await
            .expect("the first in line gets the slot")
            .unwrap();
        assert!(!second.is_finished(), "the second waits for the first");
        assert_eq!(place(&jobs, &ids[2]), Some(1));
        drop(slot);
        tokio::time::timeout(Duration::from_secs(5), second)
            .await
            .expect("then the second")
            .unwrap();
        // A ticket dropped before its slot leaves the line.
        let gone = q.enter(&jobs, &job(&jobs));
        assert_eq!(q_waiting(&q), 1);
        drop(gone);
        assert_eq!(q_waiting(&q), 0);
    }

    #[test]
    fn plan_workers_is_one_to_256_and_defaults_to_the_cores() {
        use crate::daemon::DaemonConfig;
        assert_eq!(
            DaemonConfig::from_yaml("port: 1\n").unwrap().plan_workers,
            None
        );
        assert!(default_workers() >= 1);
        for ok in [1, 256] {
            let cfg = DaemonConfig::from_yaml(&format!("plan_workers: {ok}\n")).unwrap();
            assert_eq!(cfg.plan_workers, Some(ok));
        }
        for bad in [0, 257] {
            let err = DaemonConfig::from_yaml(&format!("plan_workers: {bad}\n")).unwrap_err();
            assert!(err.to_string().contains("plan_workers"), "{err}");
        }
        assert!(
            DaemonConfig::from_yaml("plan_worker: 2\n").is_err(),
            "unknown keys refused"
        );
    }
}
