//! The PX4 tier: real PX4 SIH instances (`ANTPLAN_PX4_DIR`, see `px4_support`), one test binary.
//! Every test is `#[ignore]`d with the reason, so a plain `cargo test` lists them as ignored
//! rather than passing them without running; `.ci/run` runs them with `--include-ignored` when
//! `../shared/px4-sitl/run-px4.sh` exists. Run by hand:
//! `ANTPLAN_PX4_DIR=PATH/px4-sitl cargo test --test px4 -- --include-ignored`.

mod link_support;
mod px4_support;
mod sitl_support;

mod px4_daemon;
mod px4_fence;
mod px4_fly;
mod px4_inflight;
mod px4_missions;
mod px4_replan;
mod px4_sim_diff;
