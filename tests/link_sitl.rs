//! Opt-in: upload, verify, download and clear against a real autopilot in SITL.
//!
//! Set `ANTPLAN_SITL` to its endpoint, e.g. `tcpout:127.0.0.1:5760` for ArduPilot's
//! `sim_vehicle.py -v ArduCopter` (or `udpin:0.0.0.0:14550` behind its MAVProxy), or
//! `udpin:0.0.0.0:14550` for PX4's `make px4_sitl gz_x500`; or set `ANTPLAN_SITL_BIN` to an
//! `arducopter` SITL binary, which the test then starts itself (`tests/sitl_support`). `#[ignore]`d
//! (run with `--include-ignored`). The vehicle's mission is replaced and then cleared.

use crate::link_support;
use crate::sitl_support;

use antplan::link::Endpoint;
use link_support::{connect_to, mission};
use sitl_support::{Sitl, SitlOptions};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn upload_verify_download_clear_on_sitl() {
    let items = mission(25);
    // A running SITL, or one we start at the mission's home (kept alive until the end).
    let (_sitl, mut link, vehicle) = match std::env::var("ANTPLAN_SITL") {
        Ok(spec) => {
            let endpoint: Endpoint = spec.parse().unwrap_or_else(|e| panic!("ANTPLAN_SITL: {e}"));
            let (link, vehicle) = connect_to(&endpoint, None)
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            (None, link, vehicle)
        }
        Err(_) => {
            let bin = sitl_support::sitl_bin();
            let home = &items[0];
            let opts = SitlOptions::at(home.lat_deg, home.lon_deg, f64::from(home.alt_m));
            let (sitl, link, vehicle) = Sitl::start(&bin, &opts).await;
            (Some(sitl), link, vehicle)
        }
    };
    eprintln!("SITL vehicle: {}", vehicle.describe());
    let report = sitl_support::upload_download_clear(&mut link, &vehicle, &items).await;
    let verified = report.verified.as_ref().expect("verified");
    eprintln!(
        "SITL: {} items verified ({}), {} retries, {:.2} s",
        verified.items,
        verified.rules,
        report.retries(),
        (report.upload_time + report.verify_time).as_secs_f64()
    );
}
