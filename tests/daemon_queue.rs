//! The planning queue, end to end with the real binary: ten jobs submitted at once plan one
//! slot at a time (`plan_workers`), each within a time limit one job alone meets, counted from
//! when it starts planning; the jobs waiting show `queued` with their place in line. Every wait
//! is bounded.

use crate::daemon_support;

use std::time::{Duration, Instant};

use daemon_support::*;

/// A mission the ants plan in about 0.5 s on this machine type (test profile, loaded), every
/// iteration run.
fn slow_mission(n: usize) -> String {
    format!(
        "name: batch-{n}\nterrain: paper-30x30\nstart: {{row: 0, col: 0}}\ngoal: {{row: 29, col: 29}}\n\
         planner: {{ants: 100, iterations: 600, stall_iterations: 0, seed: {n}}}\ncruise_speed_m_s: 8\nvehicle: sim1\n"
    )
}

#[test]
fn ten_jobs_at_once_all_plan_within_a_limit_one_job_meets_and_show_their_place_in_line() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    // 3 s: six times what one job takes alone, less than ten jobs planning at once on two cores
    // take, and less than ten one after the other.
    let cfg = config(
        dir.path(),
        &[("sim1", &endpoint)],
        "plan_workers: 1\nplan_time_limit_s: 3\n",
    );
    let (_d, addr) = daemon(&cfg);
    let ids: Vec<String> = (0..10).map(|n| submit(addr, &slow_mission(n))).collect();

    // In line: the last one waits, and the waiting ones hold places 1, 2, ... in order. A job
    // is `queued` from its POST on and takes its place once its task starts: wait for that.
    let deadline = Instant::now() + Duration::from_secs(3);
    let last = loop {
        let last = http(addr, "GET", &format!("/missions/{}", ids[9]), None).json();
        if !last["queue_position"].is_null() || Instant::now() >= deadline {
            break last;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(last["state"], "queued", "{last}");
    assert!(last["queue_position"].as_u64().unwrap() >= 1, "{last}");
    let listed = http(addr, "GET", "/missions", None).json();
    let places: Vec<u64> = listed["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|j| j["queue_position"].as_u64())
        .collect();
    assert!(!places.is_empty(), "{listed}");
    assert_eq!(
        places,
        (1..=places.len() as u64).collect::<Vec<_>>(),
        "{listed}"
    );

    let deadline = Instant::now() + WAIT;
    for id in &ids {
        let job = wait_job(addr, id, |s| s == "done" || s == "failed");
        assert_done_and_verified(&job);
        assert!(job["queue_position"].is_null(), "{job}");
        assert!(Instant::now() < deadline);
    }
}
