use super::*;
use crate::cloud::encode_xyzi;
use crate::config::QueuePolicy;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::geometry_msgs::{Transform, TransformStamped};
use crate::msgs::tf2_msgs::TFMessage;

fn settings() -> WorkerSettings {
    WorkerSettings {
        config: Config::default(),
        tf_topic: "/tf_static".into(),
        path_topic: "/printing_path".into(),
        hardware_id: "/filament_qc".into(),
    }
}

fn job(stamp: i32, points: &[[f32; 4]]) -> Job {
    let cloud = encode_xyzi(points, Header::new(Time { sec: stamp, nanosec: 5 }, "scanner"));
    Job { cloud, received: Instant::now() }
}

fn run_jobs(shared: &Shared, s: &WorkerSettings, jobs: Vec<Job>, capacity: usize) -> Vec<Event> {
    let queue = BoundedQueue::new(capacity, s.config.worker.queue_policy);
    for j in jobs {
        queue.push(j);
    }
    queue.close();
    let mut events = Vec::new();
    run(&queue, shared, &SyntheticProcessor, s, &mut |e| events.push(e));
    events
}

#[test]
fn missing_plan_and_pose_are_reported_not_panicked() {
    let shared = Shared::default();
    let events = run_jobs(&shared, &settings(), vec![job(1, &[[0.0, 0.0, 0.0, 0.0]])], 1);
    let Event::Failed { reason, diagnostics, stamp_ns } = &events[0] else { panic!("{events:?}") };
    assert!(reason.contains("no transform from \"scanner\" to \"wall\""), "{reason}");
    assert_eq!(*stamp_ns, 1_000_000_005);
    assert_eq!(diagnostics.status[0].level, DiagnosticStatus::ERROR);
    let mut s = settings();
    s.config.frames.static_scanner_pose = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let events = run_jobs(&shared, &s, vec![job(1, &[[0.0, 0.0, 0.0, 0.0]])], 1);
    let Event::Failed { reason, .. } = &events[0] else { panic!("{events:?}") };
    assert!(reason.contains("no printing path received on /printing_path"), "{reason}");
}

#[test]
fn results_carry_the_scan_stamp_and_use_the_tf_pose() {
    let shared = Shared::default();
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05, 0.10] });
    // Scanner frame shifted by +1 m in y: design y = scanner y + 1.
    let pose = pose_from_tf([0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
    let t = TransformStamped {
        header: Header::new(Time::default(), "wall"),
        child_frame_id: "scanner".into(),
        transform: Transform::from_pose(&pose),
    };
    lock(&shared.tf).insert(&TFMessage { transforms: vec![t] }, true);
    let points = [[0.5, -1.004, 0.02, 0.0], [0.5, -1.002, 0.07, 0.0], [0.2, -1.004, 0.08, 0.0]];
    let events = run_jobs(&shared, &settings(), vec![job(3, &points)], 1);
    let Event::Done { published, diagnostics, .. } = &events[0] else { panic!("{events:?}") };
    assert_eq!(published.filaments.header.stamp, Time { sec: 3, nanosec: 5 });
    assert_eq!(published.filaments.header.frame_id, "wall");
    assert_eq!(published.quality.header, published.filaments.header);
    assert!((published.filaments.filaments[0].deviation_mean - 0.004).abs() < 1e-6);
    assert!((published.filaments.filaments[1].deviation_mean - 0.003).abs() < 1e-6);
    assert!(published.deviation_map.is_some());
    let st = &diagnostics.status[0];
    assert_eq!(st.level, DiagnosticStatus::OK, "{st:?}");
    assert!(st.values.iter().any(|kv| kv.key == "points_kept" && kv.value == "3"));
    assert!(st.values.iter().any(|kv| kv.key == "time_decode_ms"));
}

#[test]
fn slow_processing_warns_with_the_threshold_in_the_text() {
    struct Slow;
    impl Processor for Slow {
        fn process(&self, p: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, String> {
            std::thread::sleep(Duration::from_millis(30));
            SyntheticProcessor.process(p, pose, plan)
        }
    }
    let shared = Shared::default();
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05] });
    let mut s = settings();
    s.config.frames.static_scanner_pose = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    s.config.diagnostics.max_processing_time = 0.01;
    let queue = BoundedQueue::new(1, QueuePolicy::Latest);
    queue.push(job(1, &[[0.0, 0.0, 0.02, 0.0]]));
    queue.close();
    let mut events = Vec::new();
    run(&queue, &shared, &Slow, &s, &mut |e| events.push(e));
    let Event::Done { diagnostics, .. } = &events[0] else { panic!("{events:?}") };
    assert_eq!(diagnostics.status[0].level, DiagnosticStatus::WARN);
    assert!(
        diagnostics.status[0].message.contains("max_processing_time = 0.01 s"),
        "{}",
        diagnostics.status[0].message
    );
}

#[test]
fn a_full_queue_keeps_the_latest_scan() {
    let shared = Shared::default();
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05] });
    let mut s = settings();
    s.config.frames.static_scanner_pose = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let jobs = (1..=3).map(|k| job(k, &[[0.0, 0.0, 0.02, 0.0]])).collect();
    let events = run_jobs(&shared, &s, jobs, 1);
    assert_eq!(events.len(), 1);
    let Event::Done { published, diagnostics, .. } = &events[0] else { panic!("{events:?}") };
    assert_eq!(published.filaments.header.stamp.sec, 3);
    assert!(diagnostics.status[0].values.iter().any(|kv| kv.key == "queue_drops" && kv.value == "2"));
}

#[test]
fn a_full_queue_with_the_oldest_policy_keeps_the_first_scan() {
    let shared = Shared::default();
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05] });
    let mut s = settings();
    s.config.frames.static_scanner_pose = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    s.config.worker.queue_policy = QueuePolicy::Oldest;
    let jobs = (1..=3).map(|k| job(k, &[[0.0, 0.0, 0.02, 0.0]])).collect();
    let events = run_jobs(&shared, &s, jobs, 1);
    assert_eq!(events.len(), 1);
    let Event::Done { published, diagnostics, .. } = &events[0] else { panic!("{events:?}") };
    assert_eq!(published.filaments.header.stamp.sec, 1);
    assert!(diagnostics.status[0].values.iter().any(|kv| kv.key == "queue_drops" && kv.value == "2"));
}
