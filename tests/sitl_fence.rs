//! Opt-in: the geofence and the rally points on a real ArduCopter SITL (`ANTPLAN_SITL_BIN`, see
//! `tests/sitl_support`): an inclusion polygon, an exclusion polygon and circle, a return point and
//! two rally points uploaded and verified by reading them back under the ArduPilot rules, the same
//! lists read back from our simulated vehicle and compared field by field with SITL's copy (every
//! difference is printed: the sim must store what ArduPilot stores), FENCE_ALT_MAX set and
//! confirmed by its PARAM_VALUE echo, then both lists cleared by type with the mission untouched.

use crate::link_support;
use crate::sitl_support;

use antplan::link::ops::{self, HomeItem, UploadOptions};
use antplan::link::sim::{Sim, SimConfig};
use antplan::link::verify::{compare, CompareRules};
use antplan::link::{Link, MissionList, TransferConfig, Vehicle};
use antplan::mission::MissionItem;
use link_support::{connect_to, fence_around, rally_around};
use sitl_support::{Sitl, SitlOptions};

const HOME: (f64, f64, f64) = (46.5, 8.25, 500.0);

fn opts() -> UploadOptions {
    UploadOptions {
        transfer: TransferConfig::default(),
        verify: true,
        home_item: HomeItem::Auto,
        rules: None,
    }
}

/// Uploads fence and rally (verified), reads them back.
async fn round_trip(link: &mut Link, vehicle: &Vehicle) -> [Vec<MissionItem>; 2] {
    let mut back = [Vec::new(), Vec::new()];
    for (k, (list, items)) in [
        (MissionList::Fence, fence_around(HOME.0, HOME.1)),
        (MissionList::Rally, rally_around(HOME.0, HOME.1)),
    ]
    .into_iter()
    .enumerate()
    {
        let report = ops::upload_list(link, vehicle, list, &items, &opts(), &mut |_, _| {})
            .await
            .unwrap_or_else(|e| panic!("{list} upload: {e}"));
        let verified = report.verified.expect("read back");
        eprintln!(
            "{list}: {} items verified ({})",
            verified.items, verified.rules
        );
        back[k] = ops::download_list(
            link,
            vehicle,
            list,
            TransferConfig::default(),
            &mut |_, _| {},
        )
        .await
        .unwrap_or_else(|e| panic!("{list} download: {e}"))
        .items;
        compare(
            &items,
            &back[k],
            &CompareRules::ardupilot(false).for_list(list),
        )
        .unwrap_or_else(|m| panic!("{list}: {m}"));
    }
    back
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs ANTPLAN_SITL_BIN=PATH/arducopter (the SITL tier; .ci/run sets it)"]
async fn fence_rally_and_fence_params_on_sitl() {
    let bin = sitl_support::sitl_bin();
    let (_sitl, mut link, vehicle) =
        Sitl::start(&bin, &SitlOptions::at(HOME.0, HOME.1, HOME.2)).await;
    let mission_before = ops::download(
        &mut link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap()
    .items
    .len();
    let sitl_back = round_trip(&mut link, &vehicle).await;

    // The same through our simulated vehicle: it must store what ArduPilot stores.
    let sim = Sim::spawn(SimConfig::new("udpin:127.0.0.1:0".parse().unwrap()))
        .await
        .unwrap();
    let (mut sim_link, sim_vehicle) = connect_to(&sim.gcs_endpoint(), None).await.unwrap();
    let sim_back = round_trip(&mut sim_link, &sim_vehicle).await;
    let mut differences = Vec::new();
    for (k, list) in [MissionList::Fence, MissionList::Rally]
        .into_iter()
        .enumerate()
    {
        if let Err(m) = compare(
            &sitl_back[k],
            &sim_back[k],
            &CompareRules::exact().for_list(list),
        ) {
            for d in &m.differences {
                differences.push(format!("{list}: {d} (SITL = uploaded, sim = read back)"));
            }
        }
    }
    for d in &differences {
        eprintln!("sim vs SITL: {d}");
    }
    assert!(differences.is_empty(), "{differences:#?}");

    let set = ops::set_params(
        &mut link,
        &vehicle,
        &[("FENCE_ALT_MAX", 120.0)],
        TransferConfig::default(),
    )
    .await
    .expect("FENCE_ALT_MAX confirmed by its echo");
    eprintln!("SITL: {set:?}");
    assert_eq!(set[0].value, 120.0);
    let read = ops::read_params(
        &mut link,
        &vehicle,
        &["FENCE_MARGIN", "FENCE_TYPE", "FENCE_ENABLE", "FENCE_ACTION"],
        TransferConfig::default(),
    )
    .await
    .expect("fence parameters read");
    for r in &read {
        eprintln!("SITL: {} = {} ({})", r.name, r.value, r.param_type);
    }
    let sim_read = ops::read_params(
        &mut sim_link,
        &sim_vehicle,
        &["FENCE_MARGIN", "FENCE_TYPE", "FENCE_ENABLE", "FENCE_ACTION"],
        TransferConfig::default(),
    )
    .await
    .unwrap();
    for (a, b) in read.iter().zip(&sim_read) {
        if (a.value, &a.param_type) != (b.value, &b.param_type) {
            eprintln!(
                "sim vs SITL: {} is {} ({}) on SITL, {} ({}) on the sim",
                a.name, a.value, a.param_type, b.value, b.param_type
            );
        }
    }

    for list in [MissionList::Fence, MissionList::Rally] {
        ops::clear_list(
            &mut link,
            &vehicle,
            list,
            TransferConfig::default(),
            &mut |_, _| {},
        )
        .await
        .unwrap_or_else(|e| panic!("{list} clear: {e}"));
        let left = ops::download_list(
            &mut link,
            &vehicle,
            list,
            TransferConfig::default(),
            &mut |_, _| {},
        )
        .await
        .unwrap();
        assert!(left.items.is_empty(), "{list}: {:?}", left.items);
    }
    let mission = ops::download(
        &mut link,
        &vehicle,
        TransferConfig::default(),
        &mut |_, _| {},
    )
    .await
    .unwrap();
    assert_eq!(
        mission.items.len(),
        mission_before,
        "the mission is untouched"
    );
}
