//! The joint hierarchy as a BVH describes it.

use super::rotation::{Axis, EulerOrder};

/// One BVH channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Position(Axis),
    Rotation(Axis),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Index of the parent joint; `None` for a root.
    pub parent: Option<usize>,
    pub offset: [f64; 3],
    /// The channels in file order (0, 3 or 6 of them).
    pub channels: Vec<Channel>,
    /// The offset of an `End Site` child, if the joint has one.
    pub end_site: Option<[f64; 3]>,
}

impl Joint {
    /// The Euler order of the rotation channels, in the order the file lists them.
    /// `None` when the joint has no rotation channels.
    pub fn euler_order(&self) -> Option<EulerOrder> {
        let axes: Vec<Axis> = self
            .channels
            .iter()
            .filter_map(|c| match c {
                Channel::Rotation(a) => Some(*a),
                Channel::Position(_) => None,
            })
            .collect();
        match axes.as_slice() {
            [a, b, c] => Some(EulerOrder([*a, *b, *c])),
            _ => None,
        }
    }

    pub fn has_position(&self) -> bool {
        self.channels
            .iter()
            .any(|c| matches!(c, Channel::Position(_)))
    }
}

/// Joints in file (depth-first) order: a parent always comes before its children.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

impl Skeleton {
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    pub fn children(&self, index: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == Some(index))
            .map(|(i, _)| i)
    }
}
