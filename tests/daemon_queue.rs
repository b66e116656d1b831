//! The planning queue, end to end with the real binary: ten jobs submitted at once plan one
//! slot at a time (`plan_workers`), each within a time limit counted from when it starts
//! planning; the jobs waiting show `queued` with their place in line. Every wait is bounded, and
//! no assertion depends on how fast the machine is: the first job plans past the limit whatever
//! the load, the others plan in a small fraction of it.

use crate::daemon_support;

use std::time::{Duration, Instant};

use daemon_support::*;

/// A mission the ants cannot finish within the limit on any machine: 100 ants for 5000
/// iterations over 200 × 200 cells (well over 20 s on the test machine).
fn endless_mission() -> String {
    "name: endless\nterrain: ../terrain/bigtujunga-200.yaml\nstart: {row: 190, col: 10}\n\
     goal: {row: 50, col: 150}\nplanner: {ants: 100, iterations: 5000, stall_iterations: 0, seed: 1}\n\
     clearance_m: 60\nmax_altitude_m: 1400\ncruise_speed_m_s: 8\nvehicle: sim1\n"
        .to_string()
}

/// A mission the ants plan in a few milliseconds (test profile): under a hundredth of the limit.
fn quick_mission(n: usize) -> String {
    format!(
        "name: batch-{n}\nterrain: paper-30x30\nstart: {{row: 0, col: 0}}\ngoal: {{row: 29, col: 29}}\n\
         planner: {{ants: 20, iterations: 40, stall_iterations: 0, seed: {n}}}\ncruise_speed_m_s: 8\nvehicle: sim1\n"
    )
}

#[test]
fn ten_jobs_at_once_plan_one_at_a_time_each_within_its_own_limit_and_show_their_place_in_line() {
    let dir = tempfile::tempdir().unwrap();
    let (_vehicle, endpoint) = sim(&[]);
    let cfg = config(
        dir.path(),
        &[("sim1", &endpoint)],
        "plan_workers: 1\nplan_time_limit_s: 3\n",
    );
    let (_d, addr) = daemon(&cfg);
    let submitted = Instant::now();
    let mut ids = vec![submit(addr, &endless_mission())];
    ids.extend((1..10).map(|n| submit(addr, &quick_mission(n))));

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

    // The first job holds the only slot until its limit stops it; the others waited in line
    // longer than the limit, and each still planned: the limit counts from the slot.
    let first = wait_job(addr, &ids[0], |s| s == "done" || s == "failed");
    assert_eq!(first["state"], "failed", "{first}");
    let reason = first["reason"].as_str().unwrap_or("");
    assert!(reason.contains("time limit 3 s"), "{first}");
    let deadline = Instant::now() + WAIT;
    for id in &ids[1..] {
        let job = wait_job(addr, id, |s| s == "done" || s == "failed");
        assert_done_and_verified(&job);
        assert!(job["queue_position"].is_null(), "{job}");
        assert!(Instant::now() < deadline);
    }
    assert!(submitted.elapsed() > Duration::from_secs(3));
}
