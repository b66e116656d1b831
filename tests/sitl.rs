//! The SITL tier: real ArduCopter SITL (`ANTPLAN_SITL_BIN`, see `sitl_support`), one test binary.
//! Every test is `#[ignore]`d with the reason, so a plain `cargo test` lists them as ignored
//! rather than passing them without running; `.ci/run` runs them with `--include-ignored` when
//! `../shared/sitl/arducopter` exists. Run by hand:
//! `ANTPLAN_SITL_BIN=PATH/arducopter cargo test --test sitl -- --include-ignored`.

mod link_support;
mod sitl_support;

mod link_sitl;
mod sitl_daemon;
mod sitl_fence;
mod sitl_flight_diff;
mod sitl_fly;
mod sitl_inflight;
mod sitl_loss;
mod sitl_missions;
mod sitl_replan;
mod sitl_serial;
mod sitl_sim_diff;
mod sitl_storage;
