//! ROS 2 name resolution: private (`~/x`), relative and absolute topic names expanded against
//! the node's namespace and name, then remapped, as rcl does.

use super::args::Remap;
use super::error::RosError;

/// Checks a node namespace (`/` or `/a/b`) and returns it without a trailing slash.
pub fn check_namespace(ns: &str) -> Result<String, RosError> {
    let bad = |reason| RosError::BadName { name: ns.to_string(), reason };
    let ns = if ns.starts_with('/') { ns.to_string() } else { format!("/{ns}") };
    if ns == "/" {
        return Ok(ns);
    }
    let trimmed = ns.trim_end_matches('/');
    for token in trimmed[1..].split('/') {
        check_token(token).map_err(bad)?;
    }
    Ok(trimmed.to_string())
}

/// Checks a node's base name.
pub fn check_node_name(name: &str) -> Result<(), RosError> {
    check_token(name).map_err(|reason| RosError::BadName { name: name.to_string(), reason })
}

fn check_token(token: &str) -> Result<(), &'static str> {
    if token.is_empty() {
        return Err("empty name component (repeated or trailing '/')");
    }
    if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err("only letters, digits and '_' are allowed");
    }
    if token.starts_with(|c: char| c.is_ascii_digit()) {
        return Err("a component must not start with a digit");
    }
    if token.contains("__") {
        return Err("repeated '_' is not allowed");
    }
    Ok(())
}

/// Expands `name` to an absolute name for node `node` in namespace `ns` (already checked).
pub fn expand(name: &str, ns: &str, node: &str) -> Result<String, RosError> {
    let bad = |reason| RosError::BadName { name: name.to_string(), reason };
    let ns_prefix = if ns == "/" { "" } else { ns };
    let full = if name == "~" {
        format!("{ns_prefix}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns_prefix}/{node}/{rest}")
    } else if name.starts_with('~') {
        return Err(bad("'~' must be followed by '/'"));
    } else if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{ns_prefix}/{name}")
    };
    if full.len() < 2 {
        return Err(bad("empty name"));
    }
    for token in full[1..].split('/') {
        check_token(token).map_err(bad)?;
    }
    Ok(full)
}

/// The absolute topic name after expansion and the first matching remapping rule (rules match
/// on expanded names; the replacement is expanded too).
pub fn resolve<'a>(
    name: &str,
    ns: &str,
    node: &str,
    remaps: impl IntoIterator<Item = &'a Remap>,
) -> Result<String, RosError> {
    let expanded = expand(name, ns, node)?;
    for rule in remaps {
        if expand(&rule.from, ns, node)? == expanded {
            return expand(&rule.to, ns, node);
        }
    }
    Ok(expanded)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(from: &str, to: &str) -> Remap {
        Remap { node: None, from: from.into(), to: to.into() }
    }

    #[test]
    fn expansion_follows_rcl() {
        assert_eq!(expand("~/filaments", "/", "filament_qc").expect("ok"), "/filament_qc/filaments");
        assert_eq!(expand("~/filaments", "/cell1", "qc").expect("ok"), "/cell1/qc/filaments");
        assert_eq!(expand("scan", "/cell1", "qc").expect("ok"), "/cell1/scan");
        assert_eq!(expand("/scan", "/cell1", "qc").expect("ok"), "/scan");
        for bad in ["~filaments", "a//b", "/a/", "1a", "a__b", "a-b", "/"] {
            assert!(expand(bad, "/", "qc").is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn remaps_match_expanded_names() {
        let rules = [remap("/scan", "/tls/points"), remap("~/markers", "viz"), remap("/scan", "/never")];
        assert_eq!(resolve("/scan", "/ns", "qc", &rules).expect("ok"), "/tls/points");
        assert_eq!(resolve("~/markers", "/ns", "qc", &rules).expect("ok"), "/ns/viz");
        assert_eq!(resolve("~/quality", "/ns", "qc", &rules).expect("ok"), "/ns/qc/quality");
    }

    #[test]
    fn namespaces_are_normalised_and_checked() {
        assert_eq!(check_namespace("/").expect("ok"), "/");
        assert_eq!(check_namespace("cell1/").expect("ok"), "/cell1");
        assert!(check_namespace("/a//b").is_err());
        assert!(check_node_name("filament_qc").is_ok());
        assert!(check_node_name("bad/name").is_err());
    }
}
