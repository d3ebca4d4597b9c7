//! The node's writers (filaments, quality, markers, deviation map, face points, diagnostics) and what the
//! worker's events become on them and in the log. A scan's diagnostics status is not published
//! here: it becomes the node's last status, which the node's loop publishes every second.

use super::NodeSetup;
use crate::msgs::diagnostic_msgs::DiagnosticArray;
use crate::msgs::diagnostic_msgs::DiagnosticStatus;
use crate::msgs::filament_qc::{FilamentArray, QualityReport};
use crate::msgs::sensor_msgs::{Image, PointCloud2};
use crate::msgs::visualization_msgs::MarkerArray;
use crate::msgs::RosMessage;
use crate::ros::bounded;
use crate::ros::error::RosError;
use crate::ros::logger::Logger;
use crate::ros::padded::Padded;
use crate::ros::topics::{Qos, DEVIATION_MAP, DIAGNOSTICS, FACE_POINTS, FILAMENTS, MARKERS, QUALITY};
use crate::ros::worker::Event;
use ros2_client::{Context, MessageTypeName, Node, Publisher};
use serde::Serialize;

pub struct Publishers {
    filaments: Publisher<Padded<FilamentArray>>,
    quality: Publisher<Padded<QualityReport>>,
    markers: Publisher<Padded<MarkerArray>>,
    deviation_map: Publisher<Padded<Image>>,
    face_points: Publisher<Padded<PointCloud2>>,
    /// Resolved names, for the start-up log.
    pub names: Vec<String>,
}

/// The `/diagnostics` writer, used by the node's loop (timer and scan results).
pub struct Diagnostics(Publisher<Padded<DiagnosticArray>>);

impl Diagnostics {
    pub fn publish(&self, msg: DiagnosticArray, log: &Logger) {
        if let Err(e) = self.0.publish(Padded::new(msg)) {
            log.warn(&format!("cannot publish diagnostics: {e}"));
        }
    }
}

fn advertise<M: RosMessage + Serialize>(
    context: &Context,
    node: &mut Node,
    setup: &NodeSetup,
    topic: &str,
    qos: Qos,
    names: &mut Vec<String>,
) -> Result<Publisher<Padded<M>>, RosError> {
    let resolved = setup.resolve(topic)?;
    let profile = qos.profile();
    // Caches bounded to the history depth: see crate::ros::bounded.
    let t = bounded::topic(context, &resolved, MessageTypeName::new(M::package(), M::type_name()), &profile)?;
    let publisher = node.create_publisher(&t, Some(profile)).map_err(RosError::dds(&resolved))?;
    names.push(resolved);
    Ok(publisher)
}

impl Publishers {
    pub fn create(context: &Context, node: &mut Node, setup: &NodeSetup) -> Result<(Self, Diagnostics), RosError> {
        let mut names = Vec::new();
        let filaments = advertise(context, node, setup, FILAMENTS, Qos::Latched, &mut names)?;
        let quality = advertise(context, node, setup, QUALITY, Qos::Latched, &mut names)?;
        let markers = advertise(context, node, setup, MARKERS, Qos::Latched, &mut names)?;
        let deviation_map = advertise(context, node, setup, DEVIATION_MAP, Qos::Volatile { depth: 1 }, &mut names)?;
        let face_points = advertise(context, node, setup, FACE_POINTS, Qos::Volatile { depth: 1 }, &mut names)?;
        let diagnostics = advertise(context, node, setup, DIAGNOSTICS, Qos::Volatile { depth: 10 }, &mut names)?;
        Ok((Self { filaments, quality, markers, deviation_map, face_points, names }, Diagnostics(diagnostics)))
    }

    /// Publishes a scan's results and logs it; returns its diagnostics status (the node's
    /// last status from now on).
    pub fn publish(&self, event: Event, log: &Logger) -> Option<DiagnosticStatus> {
        let report = |what: &str, r: Result<(), String>| {
            if let Err(e) = r {
                log.warn(&format!("cannot publish {what}: {e}"));
            }
        };
        match event {
            Event::Done { published, diagnostics, warnings, dropped } => {
                let p = *published;
                let n = p.filaments.filaments.len();
                let stamp = p.filaments.header.stamp.to_ns();
                report("filaments", self.filaments.publish(Padded::new(p.filaments)).map_err(|e| e.to_string()));
                report("quality", self.quality.publish(Padded::new(p.quality)).map_err(|e| e.to_string()));
                report("markers", self.markers.publish(Padded::new(p.markers)).map_err(|e| e.to_string()));
                if let Some(img) = p.deviation_map {
                    report("deviation map", self.deviation_map.publish(Padded::new(img)).map_err(|e| e.to_string()));
                }
                // Last, and built only now: the cloud costs time the other results need not wait for.
                if let Some(cloud) = p.face_points {
                    let cloud = cloud.build();
                    report("face points", self.face_points.publish(Padded::new(cloud)).map_err(|e| e.to_string()));
                }
                if let Some(note) = dropped {
                    log.info(&format!("scan {stamp}: {note}"));
                }
                for w in &warnings {
                    log.warn(&format!("scan {stamp}: {w}"));
                }
                let msg = diagnostics.status.first().map(|s| s.message.clone()).unwrap_or_default();
                log.info(&format!("scan {stamp}: {n} filaments published ({msg})"));
                diagnostics.status.into_iter().next()
            }
            Event::Failed { stamp_ns, error, diagnostics } => {
                log.error(&format!("scan {stamp_ns} not processed: {error}"));
                diagnostics.status.into_iter().next()
            }
        }
    }
}
