//! The node's DDS endpoints do not retain old samples (issue 12, "Memory bounded"): a scan
//! subscription made as the node makes it (`ros::bounded::topic`) and fed 140 scans of 1 MB
//! holds no more live heap after the last than after the 20th, and a latched publisher that
//! nobody subscribes to does not keep what it published. Live heap is counted by this test's
//! global allocator. RustDDS 0.15 with ros2-client's own topics kept up to 64 received scans
//! and every unread published sample; this test fails on that (checked by swapping in
//! `Node::create_topic`). Runs in a private loopback-only network namespace (needs root).

mod ros_common;

use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::sensor_msgs::PointCloud2;
use filament_qc::msgs::std_msgs::Header;
use filament_qc::ros::bounded;
use filament_qc::ros::padded::Padded;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::{Duration, Instant};

/// Bytes currently allocated through the global allocator.
static LIVE: AtomicIsize = AtomicIsize::new(0);

struct Counting;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as isize, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as isize, Ordering::Relaxed);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_add(new_size as isize - layout.size() as isize, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn live_mb() -> f64 {
    LIVE.load(Ordering::Relaxed) as f64 / 1e6
}

const SCAN_BYTES: usize = 1_000_000;

fn scan(i: usize) -> PointCloud2 {
    let stamp = Time { sec: 1000 + i as i32, nanosec: 0 };
    // Distinct bytes per scan, so no layer can share them.
    let data = (0..SCAN_BYTES).map(|k| (k + i) as u8).collect();
    PointCloud2 { header: Header::new(stamp, "scanner"), data, ..PointCloud2::default() }
}

/// As the node's `node::reliable`.
fn reliable(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable { when_full: WhenFull::DEFAULT })
        .history(History::KeepLast { depth })
}

fn context() -> Context {
    let participant = DomainParticipantBuilder::new(0).build().expect("participant");
    Context::from_domain_participant(participant).expect("context")
}

#[test]
fn dds_endpoints_do_not_retain_old_samples() {
    const NAME: &str = "dds_endpoints_do_not_retain_old_samples";
    if !ros_common::enter_loopback_netns(NAME) {
        return;
    }
    let ty = || MessageTypeName::new("sensor_msgs", "PointCloud2");
    let scan_qos = reliable(2);
    // The node's side, made as node::run makes it.
    let node_ctx = context();
    let mut node =
        node_ctx.new_node(NodeName::new("/", "memory_test_node").expect("name"), NodeOptions::new()).expect("node");
    let topic = bounded::topic(&node_ctx, "/scan", ty(), &scan_qos).expect("topic");
    let sub = node.create_subscription::<PointCloud2>(&topic, Some(scan_qos.clone())).expect("subscription");
    // The scanner's side, with a history deep enough that nothing is lost on the way.
    let pub_ctx = context();
    let mut scanner =
        pub_ctx.new_node(NodeName::new("/", "memory_test_scanner").expect("name"), NodeOptions::new()).expect("node");
    let pub_qos = reliable(4);
    let pub_topic = scanner.create_topic(&Name::parse("/scan").expect("name"), ty(), &pub_qos).expect("topic");
    let publisher = scanner.create_publisher::<Padded<PointCloud2>>(&pub_topic, Some(pub_qos)).expect("publisher");
    std::thread::sleep(Duration::from_secs(2));

    let mut after = Vec::new();
    for i in 0..140 {
        assert!(publisher.publish(Padded::new(scan(i))).is_ok(), "publish scan {i}");
        // A hang guard, not a speed requirement.
        let deadline = Instant::now() + Duration::from_secs(60);
        let got = loop {
            if let Ok(Some((cloud, _))) = sub.take() {
                break cloud;
            }
            assert!(Instant::now() < deadline, "scan {i} never arrived");
            std::thread::sleep(Duration::from_millis(1));
        };
        assert_eq!(got.header.stamp.sec, 1000 + i as i32, "scans arrive in order, none lost");
        drop(got);
        if i + 1 == 20 || i + 1 == 140 {
            // The scanner's writer drops acknowledged samples every 6 s (RustDDS rtps/writer.rs);
            // wait for that, so what is left is what the node's side keeps.
            std::thread::sleep(Duration::from_secs(8));
            after.push(live_mb());
        }
    }
    let growth = after[1] - after[0];
    println!("live heap after 20 scans {:.1} MB, after 140 {:.1} MB (+{growth:.1} MB)", after[0], after[1]);
    // Retaining even 10 of the 120 later scans would show as 10 MB.
    assert!(growth < 10.0, "the subscription path retained {growth:.1} MB over 120 scans of 1 MB");

    // A latched output nobody subscribes to: samples beyond its depth of 1 must go.
    let latched = reliable(1).durability(Durability::TransientLocal);
    let out_topic = bounded::topic(&node_ctx, "/filament_qc/markers", ty(), &latched).expect("topic");
    let output = node.create_publisher::<Padded<PointCloud2>>(&out_topic, Some(latched)).expect("publisher");
    let before = live_mb();
    for i in 0..60 {
        assert!(output.publish(Padded::new(scan(i))).is_ok(), "publish sample {i}");
    }
    // A RustDDS writer cleans its history every 6 s (rtps/writer.rs): wait for one round.
    std::thread::sleep(Duration::from_secs(8));
    let kept = live_mb() - before;
    println!("live heap held by a latched writer without subscribers after 60 samples of 1 MB: {kept:.1} MB");
    assert!(kept < 10.0, "an unsubscribed latched writer kept {kept:.1} MB of 60 samples of 1 MB");
    println!("PEER OK: memory bounded");
}
