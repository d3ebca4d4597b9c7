//! The live node (`filament-qc node`, the real binary with the shipped params file) against an
//! independent DDS implementation: Eclipse Cyclone DDS (Python, tests/python/ros_peer.py)
//! replays a recording into DDS, path first and before the node starts, and the messages the
//! node publishes must equal what the offline replay computes for the same recording. Each test
//! re-runs itself inside a private network namespace (`unshare -n`, loopback only), so no DDS
//! traffic leaves the process tree. Without root, `unshare` or the Python modules it prints a
//! note and passes, unless FQC_REQUIRE_INTEROP=1.

mod ros_common;

use ros_common::*;
use std::time::Duration;

/// demo.mcap (one scan, ~170k points): filaments, quality and markers equal the replay's, the
/// latched path published before the node started is used, and with use_sim_time the node's
/// logs carry the peer's /clock time. /diagnostics comes before the first scan ("waiting ..."),
/// under the node's fully qualified name, stamped with the node clock (sim time here).
#[test]
fn demo_recording_over_dds_matches_replay() {
    const NAME: &str = "demo_recording_over_dds_matches_replay";
    if !enter_netns(NAME) {
        return;
    }
    let rec = manifest().join("recordings/demo.mcap");
    let design = manifest().join("recordings/demo_design.stl");
    let tmp = tempfile::tempdir().expect("tempdir");
    let run =
        run_peer_and_node(&rec, &design, tmp.path(), &["-p", "use_sim_time:=true"], true, Duration::from_secs(90));
    let expected = expected_messages(&rec, &design, tmp.path(), &shipped_config());
    compare_scans(&run.doc, &expected);
    assert!(run.node_log.contains("filaments published"), "node log:\n{}", run.node_log);

    // The 1 s status from start-up, before any scan was sent.
    let before = &run.doc["before_scan"]["status"][0];
    assert!(before["message"].as_str().is_some_and(|m| m.starts_with("waiting for ")), "{before}");
    assert_eq!(before["name"], "/filament_qc: scan processing", "{before}");
    assert_eq!(before["hardware_id"], "", "{before}");
    println!("diagnostics before the first scan: {}", before["message"]);
    for s in run.doc["scans"].as_array().expect("scans") {
        let d = &s["diagnostics"];
        let st = &d["status"][0];
        assert_eq!(st["name"], "/filament_qc: scan processing", "{st}");
        assert!(st["hardware_id"].as_str().is_some_and(|h| !h.is_empty()), "no scanner frame as hardware_id: {st}");
        // Stamped with the node clock: the peer's /clock, not the scan's stamp.
        assert_eq!(
            (d["header"]["stamp"]["sec"].as_i64(), d["header"]["stamp"]["nanosec"].as_i64()),
            (Some(4242), Some(500_000_000)),
            "{d}"
        );
    }

    // use_sim_time: the node's report of the scan is stamped with the peer's /clock.
    let rosout = run.doc["rosout"].as_array().expect("rosout");
    let published: Vec<_> =
        rosout.iter().filter(|l| l["msg"].as_str().is_some_and(|m| m.contains("filaments published"))).collect();
    assert!(!published.is_empty(), "no rosout report of the scan: {rosout:?}");
    for l in published {
        assert_eq!(
            (l["stamp"]["sec"].as_i64(), l["stamp"]["nanosec"].as_i64()),
            (Some(4242), Some(500_000_000)),
            "{l}"
        );
    }
    for (i, s) in run.doc["scans"].as_array().expect("scans").iter().enumerate() {
        println!(
            "demo scan {i}: publish-to-result latency {:.3} s, of which in the node {:.3} s",
            s["latency_s"].as_f64().unwrap_or(f64::NAN),
            diagnostic_value(&s["diagnostics"], "time_total_ms") * 1e-3
        );
    }
}

/// The paper-size wall (about a million points, ~16 MB of PointCloud2) through DDS: processed,
/// answered, equal to the replay; the publish-to-result latency is printed (BENCHMARKS.md).
#[test]
fn million_point_scan_over_dds() {
    const NAME: &str = "million_point_scan_over_dds";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (rec, design) = write_paper_case(tmp.path());
    let run = run_peer_and_node(&rec, &design, tmp.path(), &[], false, Duration::from_secs(150));
    let expected = expected_messages(&rec, &design, tmp.path(), &shipped_config());
    compare_scans(&run.doc, &expected);
    let scan = &run.doc["scans"][0];
    let bytes = scan["points_bytes"].as_u64().unwrap_or(0);
    assert!(bytes > 12_000_000, "paper scan is only {bytes} bytes");
    let latency = scan["latency_s"].as_f64().unwrap_or(f64::NAN);
    // The node's own part: from the scan's arrival (reassembled) to its results, as its
    // /diagnostics report it; the rest of the latency is DDS transfer and delivery both ways.
    let node_ms = diagnostic_value(&scan["diagnostics"], "time_total_ms");
    assert!(node_ms > 0.0 && node_ms < latency * 1e3, "node time {node_ms} ms against latency {latency} s");
    println!(
        "paper scan ({bytes} bytes): publish-to-result latency {:.3} s (write call {:.3} s); in the node, \
         arrival to results {:.3} s; DDS transfer and delivery the other {:.3} s",
        latency,
        scan["write_s"].as_f64().unwrap_or(f64::NAN),
        node_ms * 1e-3,
        latency - node_ms * 1e-3
    );
    let stages: Vec<String> = diagnostic_values(&scan["diagnostics"])
        .filter(|(k, _)| k.starts_with("time_") && *k != "time_total_ms")
        .map(|(k, v)| format!("{} {v}", &k[5..k.len() - 3]))
        .collect();
    println!("paper scan, node stages (ms): {}", stages.join(", "));
}

/// The key-values of a DiagnosticArray's first status.
fn diagnostic_values(diagnostics: &serde_json::Value) -> impl Iterator<Item = (&str, &str)> {
    let values = diagnostics["status"][0]["values"].as_array().into_iter().flatten();
    values.filter_map(|kv| Some((kv["key"].as_str()?, kv["value"].as_str()?)))
}

/// A number among the values of a DiagnosticArray's first status (NaN where absent).
fn diagnostic_value(diagnostics: &serde_json::Value, key: &str) -> f64 {
    let found = diagnostic_values(diagnostics).find(|(k, _)| *k == key);
    found.and_then(|(_, v)| v.parse().ok()).unwrap_or(f64::NAN)
}
