//! The pipeline's domain types that outlive a scan: what is measured of a filament, what is
//! flagged about it, and the per-layer flags of the quality report. The filaments.json document
//! and the messages are views of these.

use serde::{Deserialize, Serialize};

/// Which boundary of a filament a flag speaks of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    Lower,
    Upper,
}

/// Something about a filament that path planning should know.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FilamentFlag {
    /// The interlayer groove on this edge was not visible over these spans [u0, u1]; the edge
    /// was bridged there, not measured (a discontinuous filament).
    Discontinuous { edge: Edge, spans: Vec<[f64; 2]> },
    /// Mean thickness off the planned layer height by more than `quality.thickness_tolerance`.
    OffPlanThickness { planned: f64, measured: f64 },
    /// Mean top (interlayer) off the planned height by more than `quality.height_tolerance`.
    OffPlanHeight { planned_top: f64, measured_top: f64 },
    /// Mean deviation from the design beyond `quality.deviation_tolerance`.
    Deviation { mean: f64 },
    /// 95th percentile of the deviation beyond `quality.bulge_tolerance`: material bulges out.
    Bulging { p95: f64 },
    /// Less than `quality.min_coverage` of the filament was measured (the rest hole-filled).
    LowCoverage { coverage: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilamentMeasures {
    /// Mean of (lower + upper) / 2 along u, metres above the bed.
    pub mean_height: f64,
    /// Mean of upper - lower along u.
    pub mean_thickness: f64,
    pub min_thickness: f64,
    pub max_thickness: f64,
    /// C2M deviation inside the filament (metres, positive = outside the design).
    pub deviation_mean: f64,
    pub deviation_min: f64,
    pub deviation_max: f64,
    /// 95th percentile of the deviation: bulging that a few stray pixels cannot fake.
    #[serde(default)]
    pub deviation_p95: f64,
    /// Fraction of the filament's pixels that were measured (not hole-filled).
    pub coverage: f64,
}

/// Flags of one planned layer in the quality report, a set of bits. The bit values are those
/// of `filament_qc_msgs/LayerQuality`'s `FLAG_*` constants (tests/ros_msg_layout.rs ties them
/// to the .msg file); only the message conversion sees the raw `u16`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LayerFlags(u16);

impl LayerFlags {
    pub const NONE: Self = Self(0);
    /// A planned layer below the material top without a filament.
    pub const NOT_FOUND: Self = Self(1);
    /// Thickness off the planned layer height by more than `quality.thickness_tolerance`.
    pub const THICKNESS: Self = Self(2);
    /// Top off the planned height by more than `quality.height_tolerance`.
    pub const HEIGHT: Self = Self(4);
    /// Mean deviation from the design beyond `quality.deviation_tolerance`.
    pub const DEVIATION: Self = Self(8);
    /// Measured less densely than `quality.min_coverage` times the whole map.
    pub const LOW_COVERAGE: Self = Self(16);
    /// An edge of the layer was bridged where its groove was not visible.
    pub const DISCONTINUOUS: Self = Self(32);
    /// Material stands proud of the design by more than `quality.bulge_tolerance`.
    pub const BULGING: Self = Self(64);

    /// Every flag with its name as the .msg spells it after `FLAG_`.
    pub const ALL: [(Self, &'static str); 7] = [
        (Self::NOT_FOUND, "NOT_FOUND"),
        (Self::THICKNESS, "THICKNESS"),
        (Self::HEIGHT, "HEIGHT"),
        (Self::DEVIATION, "DEVIATION"),
        (Self::LOW_COVERAGE, "LOW_COVERAGE"),
        (Self::DISCONTINUOUS, "DISCONTINUOUS"),
        (Self::BULGING, "BULGING"),
    ];

    pub const fn bits(self) -> u16 {
        self.0
    }

    pub const fn from_bits(bits: u16) -> Self {
        Self(bits)
    }

    pub fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0 && other.0 != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// These flags without `other`'s.
    pub fn without(self, other: Self) -> Self {
        Self(self.0 & !other.0)
    }

    /// Names of the flags set, e.g. `["THICKNESS", "BULGING"]`.
    pub fn names(self) -> Vec<&'static str> {
        Self::ALL.iter().filter(|(f, _)| self.contains(*f)).map(|(_, n)| *n).collect()
    }
}

/// How a planned layer came out, for colouring its markers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Measured and within every tolerance.
    Good,
    /// Within the geometric tolerances, but the measurement is weak: low coverage or a bridged
    /// (not seen) interlayer, so the numbers deserve less trust.
    Uncertain,
    /// Off plan: thickness, height, deviation or bulging beyond its tolerance.
    OffPlan,
}

impl Verdict {
    /// The verdict of a layer's flags (NOT_FOUND is not about a found filament and is ignored).
    pub fn of(flags: LayerFlags) -> Self {
        let geometry = LayerFlags::THICKNESS | LayerFlags::HEIGHT | LayerFlags::DEVIATION | LayerFlags::BULGING;
        if flags.bits() & geometry.bits() != 0 {
            Verdict::OffPlan
        } else if flags.without(LayerFlags::NOT_FOUND).is_empty() {
            Verdict::Good
        } else {
            Verdict::Uncertain
        }
    }

    /// Green, amber, red: the traffic-light reading print-cell staff expect.
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Verdict::Good => [20, 170, 60],
            Verdict::Uncertain => [240, 160, 0],
            Verdict::OffPlan => [220, 20, 20],
        }
    }

    /// How a person reads it.
    pub fn describe(self) -> &'static str {
        match self {
            Verdict::Good => "within tolerance",
            Verdict::Uncertain => "uncertain measurement",
            Verdict::OffPlan => "off plan",
        }
    }
}

impl std::ops::BitOr for LayerFlags {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for LayerFlags {
    fn bitor_assign(&mut self, rhs: Self) {
        self.0 |= rhs.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_the_flags() {
        assert_eq!(Verdict::of(LayerFlags::NONE), Verdict::Good);
        assert_eq!(Verdict::of(LayerFlags::NOT_FOUND), Verdict::Good);
        assert_eq!(Verdict::of(LayerFlags::LOW_COVERAGE | LayerFlags::DISCONTINUOUS), Verdict::Uncertain);
        assert_eq!(Verdict::of(LayerFlags::DISCONTINUOUS | LayerFlags::BULGING), Verdict::OffPlan);
        for f in [LayerFlags::THICKNESS, LayerFlags::HEIGHT, LayerFlags::DEVIATION] {
            assert_eq!(Verdict::of(f), Verdict::OffPlan);
        }
    }
}
