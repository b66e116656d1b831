//! What ArduCopter really stores of each command we compare params of: a mission with one item per
//! command (odd values, a relative frame on NAV_RETURN_TO_LAUNCH) goes to ArduCopter SITL, is read
//! back raw, and every param is checked against a table written here from ArduCopter 4.7's
//! readback, independently of `antplan::link::verify`'s rules; then those rules must verify the
//! readback, and must refuse it with any kept param changed. `#[ignore]`d without SITL (see
//! `tests/sitl.rs`).

use crate::link_support::mission;
use crate::sitl_support::{sitl_bin, upload_options, Sitl, SitlOptions};

use antplan::link::ops::{self, UploadOptions};
use antplan::link::verify::compare;
use antplan::link::{CompareRules, HomeItem};
use antplan::mission::{Command, Frame, MissionItem};

/// (command, params sent, params ArduCopter reads back, keeps a position).
const TABLE: &[(u16, [f32; 4], [f32; 4], bool)] = &[
    (16, [5.0, 3.0, 0.0, 90.0], [5.0, 0.0, 0.0, 0.0], true), // NAV_WAYPOINT: hold only
    (19, [129.0, 0.0, -10.0, 1.0], [129.0, 0.0, -1.0, 1.0], true), // NAV_LOITER_TIME
    (18, [3.0, 0.0, 20.0, 0.0], [3.0, 0.0, 20.0, 0.0], true), // NAV_LOITER_TURNS
    (112, [7.5, 0.0, 0.0, 0.0], [7.5, 0.0, 0.0, 0.0], false), // CONDITION_DELAY
    (183, [9.0, 1500.0, 0.0, 0.0], [9.0, 1500.0, 0.0, 0.0], false), // DO_SET_SERVO
    (178, [1.0, 7.5, 50.0, 0.0], [1.0, 7.5, 50.0, 0.0], false), // DO_CHANGE_SPEED
    (177, [2.0, 3.0, 0.0, 0.0], [2.0, 3.0, 0.0, 0.0], false), // DO_JUMP to item 2, 3 times
    (20, [0.0; 4], [0.0; 4], false), // NAV_RETURN_TO_LAUNCH (sent in frame 3)
];

fn items() -> Vec<MissionItem> {
    let base = mission(4);
    let mut items = vec![base[0].clone()];
    for (k, &(command, params, _, located)) in TABLE.iter().enumerate() {
        let mut item = base[1].clone();
        item.seq = k as u16 + 1;
        item.command = Command(command);
        item.params = params;
        if !located {
            item.frame = Frame::GLOBAL_RELATIVE_ALT;
        }
        items.push(item);
    }
    items
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn arducopter_stores_each_command_as_our_rules_say() {
    let bin = sitl_bin();
    let sent = items();
    let home = &sent[0];
    let (_sitl, mut link, vehicle) = Sitl::start(
        &bin,
        &SitlOptions::at(home.lat_deg, home.lon_deg, f64::from(home.alt_m)),
    )
    .await;
    let opts = UploadOptions {
        home_item: HomeItem::Auto,
        ..upload_options()
    };
    let report = ops::upload(&mut link, &vehicle, &sent, &opts, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("upload: {e}"));
    assert!(report.verified.is_some(), "verified by our rules");
    let got = ops::download(&mut link, &vehicle, opts.transfer, &mut |_, _| {})
        .await
        .unwrap_or_else(|e| panic!("download: {e}"))
        .items;
    assert_eq!(got.len(), sent.len());
    for (k, &(command, _, back, located)) in TABLE.iter().enumerate() {
        let g = &got[k + 1];
        assert_eq!(g.command.0, command);
        assert_eq!(g.params, back, "command {command}: params read back");
        if !located {
            assert_eq!(
                (g.frame, g.lat_deg, g.lon_deg, g.alt_m),
                (Frame::GLOBAL, 0.0, 0.0, 0.0),
                "command {command} keeps no position"
            );
        }
    }
    let rules = CompareRules::for_autopilot(vehicle.autopilot, vehicle.mav_type);
    compare(&sent, &got, &rules).unwrap_or_else(|e| panic!("{e}"));
    // Any kept param changed is caught: no false "verified".
    for (k, &(command, _, back, _)) in TABLE.iter().enumerate() {
        for (i, &v) in back.iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            let mut changed = got.clone();
            changed[k + 1].params[i] = v + 1.0;
            assert!(
                compare(&sent, &changed, &rules).is_err(),
                "command {command} param {} changed to {} verified",
                i + 1,
                v + 1.0
            );
        }
    }
}
