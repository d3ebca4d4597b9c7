//! How far the node looks for peers, read from the environment as rcl (Jazzy) reads it:
//! `ROS_LOCALHOST_ONLY=1` (Humble's switch, deprecated since Iron) wins and means localhost;
//! otherwise `ROS_AUTOMATIC_DISCOVERY_RANGE` is `SUBNET` (the default when unset),
//! `LOCALHOST`, `OFF` or `SYSTEM_DEFAULT`, and any other value is taken as `LOCALHOST`, as rcl
//! does; `ROS_STATIC_PEERS` lists extra hosts, `;`-separated.
//!
//! What RustDDS 0.15 can do with it ([`Discovery::apply`]): it can restrict the interfaces
//! used for multicast and announced in discovery (`with_only_networks`) and announce itself to
//! the localhost discovery ports (`same_host_loopback`). It has no initial-peers list, so static
//! peers cannot be contacted first: the node answers a peer that lists this host among *its*
//! static peers, but does not reach out itself. `OFF` is as close as RustDDS comes: no
//! interface is announced or joined and no localhost announcement is sent, but the sockets stay
//! bound, so a peer that contacts the node directly is still answered. docs/node.md says this.

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use std::net::{IpAddr, Ipv4Addr};

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    Subnet,
    Localhost,
    Off,
    SystemDefault,
}

/// The discovery scope the environment asks for, and what the node will say about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Discovery {
    pub range: Range,
    /// From `ROS_STATIC_PEERS` (none when the range is OFF or localhost-only is on, as in rcl).
    pub static_peers: Vec<String>,
    /// Warnings for the start-up log: what was overridden or cannot be honoured.
    pub notes: Vec<String>,
}

/// rmw's limit on `ROS_STATIC_PEERS` entries.
const MAX_STATIC_PEERS: usize = 32;

impl Discovery {
    /// From the three variables' values (None = unset).
    pub fn from_env(range: Option<&str>, static_peers: Option<&str>, localhost_only: Option<&str>) -> Self {
        let mut notes = Vec::new();
        let peers: Vec<String> = static_peers
            .unwrap_or("")
            .split(';')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(str::to_string)
            .collect();
        if localhost_only.map(str::trim) == Some("1") {
            if range.is_some_and(|r| !r.trim().is_empty()) || !peers.is_empty() {
                notes.push(
                    "ROS_LOCALHOST_ONLY=1 is set: ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS are ignored \
                     (as rcl does; ROS_LOCALHOST_ONLY is deprecated since Iron)"
                        .to_string(),
                );
            }
            return Self { range: Range::Localhost, static_peers: Vec::new(), notes };
        }
        let range = match range.map(str::trim).unwrap_or("") {
            "" | "SUBNET" => Range::Subnet,
            "LOCALHOST" => Range::Localhost,
            "OFF" => Range::Off,
            "SYSTEM_DEFAULT" => Range::SystemDefault,
            other => {
                notes.push(format!(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE={other:?} is not SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT; \
                     using LOCALHOST, as rcl does"
                ));
                Range::Localhost
            }
        };
        let mut static_peers = peers;
        if range == Range::Off && !static_peers.is_empty() {
            notes.push("ROS_AUTOMATIC_DISCOVERY_RANGE is OFF: ROS_STATIC_PEERS is ignored, as rcl does".to_string());
            static_peers.clear();
        }
        if static_peers.len() > MAX_STATIC_PEERS {
            notes.push(format!(
                "ROS_STATIC_PEERS lists {} hosts; only the first {MAX_STATIC_PEERS} count, as in rmw",
                static_peers.len()
            ));
            static_peers.truncate(MAX_STATIC_PEERS);
        }
        if !static_peers.is_empty() {
            notes.push(format!(
                "ROS_STATIC_PEERS ({}) cannot be contacted by RustDDS 0.15, which has no initial-peers list: this node \
                 answers those hosts when they list this one among their own static peers (see docs/node.md)",
                static_peers.join(";")
            ));
        }
        if range == Range::Off {
            notes.push(
                "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: this node announces itself nowhere, but RustDDS keeps its sockets \
                 open, so a peer that contacts it directly is still answered"
                    .to_string(),
            );
        }
        Self { range, static_peers, notes }
    }

    /// From this process's environment.
    pub fn from_process_env() -> Self {
        let var = |n: &str| std::env::var(n).ok();
        Self::from_env(
            var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref(),
            var("ROS_STATIC_PEERS").as_deref(),
            var("ROS_LOCALHOST_ONLY").as_deref(),
        )
    }

    /// The interfaces RustDDS may use (None: all of them) and whether it announces itself on
    /// the localhost discovery ports.
    pub fn transport(&self) -> (Option<Vec<IpAddr>>, bool) {
        match self.range {
            Range::Subnet | Range::SystemDefault => (None, true),
            Range::Localhost => (Some(vec![IpAddr::V4(Ipv4Addr::LOCALHOST)]), true),
            Range::Off => (Some(Vec::new()), false),
        }
    }

    /// One line for the start-up log.
    pub fn describe(&self) -> String {
        let range = match self.range {
            Range::Subnet => "SUBNET (multicast on every interface)",
            Range::Localhost => "LOCALHOST (loopback only)",
            Range::Off => "OFF",
            Range::SystemDefault => "SYSTEM_DEFAULT (RustDDS's default: as SUBNET)",
        };
        format!("discovery range {range}")
    }

    /// `builder` with this scope applied.
    pub fn apply(&self, builder: DomainParticipantBuilder) -> DomainParticipantBuilder {
        let (networks, loopback) = self.transport();
        let builder = builder.same_host_loopback(loopback);
        match networks {
            Some(n) => builder.with_only_networks(n),
            None => builder,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unset_is_subnet_without_notes() {
        let d = Discovery::from_env(None, None, None);
        assert_eq!(d, Discovery { range: Range::Subnet, static_peers: vec![], notes: vec![] });
        assert_eq!(d.transport(), (None, true));
    }

    #[test]
    fn localhost_restricts_to_loopback() {
        let d = Discovery::from_env(Some("LOCALHOST"), None, None);
        assert_eq!(d.range, Range::Localhost);
        assert_eq!(d.transport(), (Some(vec![IpAddr::V4(Ipv4Addr::LOCALHOST)]), true));
        assert!(d.notes.is_empty());
    }

    #[test]
    fn localhost_only_wins_and_says_what_it_ignored() {
        let d = Discovery::from_env(Some("SUBNET"), Some("10.0.0.2"), Some("1"));
        assert_eq!(d.range, Range::Localhost);
        assert!(d.static_peers.is_empty());
        assert_eq!(d.notes.len(), 1, "{:?}", d.notes);
        assert!(d.notes[0].starts_with("ROS_LOCALHOST_ONLY=1 is set"), "{}", d.notes[0]);
        // "0" is not localhost-only.
        assert_eq!(Discovery::from_env(None, None, Some("0")).range, Range::Subnet);
    }

    #[test]
    fn an_unknown_range_is_localhost_with_a_note() {
        let d = Discovery::from_env(Some("0"), None, None);
        assert_eq!(d.range, Range::Localhost);
        assert!(d.notes[0].contains("ROS_AUTOMATIC_DISCOVERY_RANGE=\"0\""), "{:?}", d.notes);
    }

    #[test]
    fn static_peers_are_parsed_and_their_limit_is_stated() {
        let d = Discovery::from_env(None, Some(" 192.168.0.7 ;;robot.local;"), None);
        assert_eq!(d.static_peers, vec!["192.168.0.7".to_string(), "robot.local".to_string()]);
        assert!(d.notes.iter().any(|n| n.contains("cannot be contacted by RustDDS")), "{:?}", d.notes);
    }

    #[test]
    fn off_drops_static_peers_and_announces_nothing() {
        let d = Discovery::from_env(Some("OFF"), Some("10.1.1.1"), None);
        assert_eq!(d.range, Range::Off);
        assert!(d.static_peers.is_empty());
        assert_eq!(d.transport(), (Some(vec![]), false));
        assert!(d.notes.iter().any(|n| n.contains("ROS_STATIC_PEERS is ignored")), "{:?}", d.notes);
    }
}
