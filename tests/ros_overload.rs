//! Overload on the live node (issue 12, "Overload"): scans arriving faster than they are
//! processed go through the bounded queue (`worker.queue_length` 1, `worker.queue_policy`
//! latest), and every scan received is accounted for on `/diagnostics`: processed, failed, or
//! dropped by the queue and counted in `queue_drops`, each drop logged once with the policy
//! that made it. The Cyclone DDS peer (tests/python/ros_peer.py --burst) sends 8 copies of the
//! demo scan 20 ms apart, in a private loopback-only network namespace. The memory side of
//! overload is `bench soak --rate 16` (BENCHMARKS.md).

mod ros_common;

use ros_common::*;

#[test]
fn a_burst_of_scans_is_queued_dropped_and_counted_on_diagnostics() {
    const NAME: &str = "a_burst_of_scans_is_queued_dropped_and_counted_on_diagnostics";
    if !enter_netns(NAME) {
        return;
    }
    const SENT: u64 = 8;
    let rec = manifest().join("recordings/demo.mcap");
    let design = manifest().join("recordings/demo_design.stl");
    let tmp = tempfile::tempdir().expect("tempdir");
    let options = RunOptions {
        node_args: &["-p", "worker.queue_length:=1", "-p", "worker.queue_policy:=latest"],
        peer_flags: &["--burst", "8"],
        ..Default::default()
    };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    let c = &run.doc["burst"];
    let n = |k: &str| c[k].as_u64().unwrap_or_else(|| panic!("no {k} in {c}"));
    assert_eq!(n("scans_received"), SENT, "every scan arrives over loopback: {c}");
    assert_eq!(n("scans_processed") + n("scans_failed") + n("queue_drops"), SENT, "{c}");
    assert_eq!(n("scans_failed"), 0, "{c}");
    // The worker is busy with the first scan (about 0.25 s) while the other 7 arrive (0.14 s).
    assert!(n("queue_drops") >= 1, "nothing was dropped: {c}");
    let dropped = run
        .node_log
        .lines()
        .filter(|l| l.contains("ros::logger:") && l.contains("worker busy: dropped scan "))
        .collect::<Vec<_>>();
    assert_eq!(dropped.len() as u64, n("queue_drops"), "{}", run.node_log);
    assert!(dropped.iter().all(|l| l.ends_with(" for a newer one (worker.queue_policy: latest)")), "{dropped:?}");
}
