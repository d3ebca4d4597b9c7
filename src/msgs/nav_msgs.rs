//! nav_msgs: the printing path.

use super::geometry_msgs::PoseStamped;
use super::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `nav_msgs/msg/Path`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Path {
    pub header: Header,
    pub poses: Vec<PoseStamped>,
}
