use super::*;
use crate::core::config::QueuePolicy;
use crate::core::geometry::pose_from_tf;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::convert::encode_xyzi;
use crate::msgs::geometry_msgs::{Transform, TransformStamped};
use crate::msgs::tf2_msgs::TFMessage;

fn settings() -> WorkerSettings {
    WorkerSettings {
        config: Config::default(),
        tf_topics: "/tf_static or /tf".into(),
        path_topic: "/printing_path".into(),
        status_name: "/filament_qc: scan processing".into(),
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
    // Not held (waiting.timeout 0): the errors come at once.
    let mut s = settings();
    s.config.waiting.timeout = 0.0;
    let events = run_jobs(&shared, &s, vec![job(1, &[[0.0, 0.0, 0.0, 0.0]])], 1);
    let Event::Failed { error, diagnostics, stamp_ns } = &events[0] else { panic!("{events:?}") };
    let reason = error.to_string();
    assert!(reason.contains("no transform from \"scanner\" to \"wall\" on /tf_static or /tf"), "{reason}");
    assert!(matches!(error, ScanError::NoTransform { .. }));
    assert_eq!(*stamp_ns, 1_000_000_005);
    assert_eq!(diagnostics.status[0].level, DiagnosticStatus::ERROR);
    s.config.frames.static_scanner_pose = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    // A point with a return: an empty cloud would be refused before the plan is asked for.
    let events = run_jobs(&shared, &s, vec![job(1, &[[1.0, 0.0, 0.0, 0.0]])], 1);
    let Event::Failed { error, .. } = &events[0] else { panic!("{events:?}") };
    assert_eq!(error, &ScanError::NoPlan { topic: "/printing_path".into() });
    assert_eq!(error.to_string(), "no printing path received on /printing_path yet");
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
    crate::msgs::convert::insert_tf(&mut lock(&shared.tf), &TFMessage { transforms: vec![t] }, true);
    let points = [[0.5, -1.004, 0.02, 0.0], [0.5, -1.002, 0.07, 0.0], [0.2, -1.004, 0.08, 0.0]];
    let events = run_jobs(&shared, &settings(), vec![job(3, &points)], 1);
    let Event::Done { published, diagnostics, .. } = &events[0] else { panic!("{events:?}") };
    assert_eq!(published.filaments.header.stamp, Time { sec: 3, nanosec: 5 });
    assert_eq!(published.filaments.header.frame_id, "wall");
    assert_eq!(published.quality.header, published.filaments.header);
    assert!((published.filaments.filaments[0].deviation_mean - 0.004).abs() < 1e-6);
    assert!((published.filaments.filaments[1].deviation_mean - 0.003).abs() < 1e-6);
    assert!(published.deviation_map.is_some());
    // ~/face_points: one point per point kept, in the design frame at the scan's stamp, with
    // the deviation and the filament each lies in.
    let cloud = published.face_points.as_ref().expect("face points").build();
    assert_eq!((cloud.width, cloud.header.clone()), (3, published.filaments.header.clone()));
    let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["x", "y", "z", "deviation", "filament"]);
    let filament_of = |i: usize| u32::from_le_bytes(cloud.data[i * 20 + 16..i * 20 + 20].try_into().expect("4 bytes"));
    assert_eq!([filament_of(0), filament_of(1), filament_of(2)], [1, 2, 2]);
    let st = &diagnostics.status[0];
    assert_eq!(st.level, DiagnosticStatus::OK, "{st:?}");
    assert!(st.values.iter().any(|kv| kv.key == "points_kept" && kv.value == "3"));
    assert!(st.values.iter().any(|kv| kv.key == "time_decode_ms"));
    // Which scan it reports on, by what scanner, under the node's fully qualified name.
    assert!(st.values.iter().any(|kv| kv.key == LAST_SCAN_STAMP && kv.value == "3000000005"), "{st:?}");
    assert_eq!(st.hardware_id, "scanner");
    assert_eq!(st.name, "/filament_qc: scan processing");
}

#[test]
fn face_points_are_left_out_when_switched_off() {
    let shared = Shared::default();
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05] });
    let mut s = settings();
    s.config.frames.static_scanner_pose = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    s.config.worker.publish_face_points = false;
    let events = run_jobs(&shared, &s, vec![job(1, &[[0.0, 0.0, 0.02, 0.0]])], 1);
    let Event::Done { published, .. } = &events[0] else { panic!("{events:?}") };
    assert!(published.face_points.is_none());
}

#[test]
fn slow_processing_warns_with_the_threshold_in_the_text() {
    struct Slow;
    impl Processor for Slow {
        fn process(&self, p: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, ScanError> {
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
fn each_scan_uses_the_dynamic_transform_at_its_own_stamp() {
    let shared = Shared::default();
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05, 0.10] });
    // The scanner moves 10 mm towards the wall between t = 1 s and t = 3 s (on /tf).
    let at = |sec: i32, y: f64| TransformStamped {
        header: Header::new(Time { sec, nanosec: 5 }, "wall"),
        child_frame_id: "scanner".into(),
        transform: Transform::from_pose(&pose_from_tf([0.0, y, 0.0], [0.0, 0.0, 0.0, 1.0])),
    };
    let msg = TFMessage { transforms: vec![at(1, 1.0), at(3, 1.010)] };
    crate::msgs::convert::insert_tf(&mut lock(&shared.tf), &msg, false);
    let points = [[0.5, -1.004, 0.02, 0.0]];
    let deviation = |stamp: i32| {
        let events = run_jobs(&shared, &settings(), vec![job(stamp, &points)], 1);
        let Event::Done { published, .. } = &events[0] else { panic!("{events:?}") };
        published.filaments.filaments[0].deviation_mean
    };
    // Deviation is -y in the design frame: 0.004 at t = 1 s, 0.004 - 0.010 at 3 s, halfway at 2 s.
    assert!((deviation(1) - 0.004).abs() < 1e-6);
    assert!((deviation(3) + 0.006).abs() < 1e-6);
    assert!((deviation(2) + 0.001).abs() < 1e-6);
}

/// The scanner's pose in the wall frame, on /tf_static, as the node inserts it.
fn static_pose(shared: &Shared) {
    let t = TransformStamped {
        header: Header::new(Time::default(), "wall"),
        child_frame_id: "scanner".into(),
        transform: Transform::from_pose(&pose_from_tf([0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0])),
    };
    crate::msgs::convert::insert_tf(&mut lock(&shared.tf), &TFMessage { transforms: vec![t] }, true);
}

#[test]
fn a_scan_before_its_transform_and_path_waits_and_is_then_processed() {
    let shared = std::sync::Arc::new(Shared::default());
    let queue = std::sync::Arc::new(BoundedQueue::new(1, QueuePolicy::Latest));
    let worker = {
        let (shared, queue) = (shared.clone(), queue.clone());
        std::thread::spawn(move || {
            let mut events = Vec::new();
            run(&queue, &shared, &SyntheticProcessor, &settings(), &mut |e| events.push(e));
            events
        })
    };
    queue.push(job(3, &[[0.5, -1.004, 0.02, 0.0]]));
    // The scan is held, not failed, while the transform and the path are missing.
    let held = || lock(&shared.counters).scans_waiting;
    let deadline = Instant::now() + Duration::from_secs(10);
    while held() != 1 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(held(), 1);
    static_pose(&shared);
    *lock(&shared.plan) = Some(PrintPlan { layer_tops: vec![0.05, 0.10] });
    while lock(&shared.counters).scans_processed == 0 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    queue.close();
    let events = worker.join().expect("worker");
    assert_eq!(events.len(), 1, "{events:?}");
    let Event::Done { published, .. } = &events[0] else { panic!("{events:?}") };
    assert!((published.filaments.filaments[0].deviation_mean - 0.004).abs() < 1e-6);
    assert_eq!(held(), 0);
}

#[test]
fn held_scans_time_out_or_are_displaced_naming_what_is_missing() {
    let shared = Shared::default();
    static_pose(&shared);
    let mut s = settings();
    s.config.waiting.timeout = 0.05;
    s.config.waiting.max_scans = 1;
    let queue = BoundedQueue::new(4, QueuePolicy::Latest);
    queue.push(job(1, &[[0.0, 0.0, 0.02, 0.0]]));
    queue.push(job(2, &[[0.0, 0.0, 0.02, 0.0]]));
    let mut events = Vec::new();
    std::thread::scope(|scope| {
        scope.spawn(|| {
            std::thread::sleep(Duration::from_millis(600));
            queue.close();
        });
        run(&queue, &shared, &SyntheticProcessor, &s, &mut |e| events.push(e));
    });
    let errors: Vec<String> = events
        .iter()
        .map(|e| match e {
            Event::Failed { error, .. } => error.to_string(),
            Event::Done { .. } => panic!("processed without a path: {e:?}"),
        })
        .collect();
    assert_eq!(errors.len(), 2, "{errors:?}");
    // Scan 1 is pushed out by scan 2 (one held at a time); scan 2 times out.
    assert!(
        errors[0].starts_with("no printing path received on /printing_path yet (held, then displaced"),
        "{errors:?}"
    );
    assert!(errors[0].contains("waiting.max_scans = 1"), "{errors:?}");
    assert!(errors[1].contains("waiting.timeout = 0.05 s"), "{errors:?}");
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
