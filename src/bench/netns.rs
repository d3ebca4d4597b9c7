//! Running a benchmark inside a private network namespace with only loopback up, the way the
//! DDS tests do (tests/ros_common): DDS discovery and data then never leave the machine.

use std::process::Command;

/// Set in the re-executed process, which is already inside the namespace.
pub const IN_NETNS: &str = "FQC_IN_NETNS";

/// Brings loopback up with multicast (RTPS discovery) and execs the command given after it.
const SETUP: &str = "ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";

/// Where the caller is.
pub enum Netns {
    /// Already inside the private namespace: go on.
    Inside,
    /// The command ran to completion in a namespace of its own with this exit code.
    Ran(i32),
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status").ok().is_some_and(|s| {
        s.lines()
            .find(|l| l.starts_with("Uid:"))
            .and_then(|l| l.split_whitespace().nth(2))
            .is_some_and(|uid| uid == "0")
    })
}

/// Inside the namespace: `Inside`. Outside: re-runs this program with the same arguments in a
/// new network namespace (`unshare -n` as root, `unshare -rn`, a user namespace, otherwise) and
/// returns its exit code. Never falls back to the host network.
pub fn enter() -> Result<Netns, String> {
    if std::env::var_os(IN_NETNS).is_some() {
        return Ok(Netns::Inside);
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program to re-run it: {e}"))?;
    let flags = if is_root() { "-n" } else { "-rn" };
    let status = Command::new("unshare")
        .args([flags, "--", "sh", "-c", SETUP])
        .arg(&exe)
        .args(std::env::args_os().skip(1))
        .env(IN_NETNS, "1")
        .env_remove("ROS_DOMAIN_ID")
        .status()
        .map_err(|e| format!("cannot run `unshare {flags}` (util-linux) for a private network namespace: {e}"))?;
    match status.code() {
        Some(code) => Ok(Netns::Ran(code)),
        None => Err(format!("the run in the private network namespace was killed ({status})")),
    }
}
