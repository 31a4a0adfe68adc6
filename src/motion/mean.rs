//! The mean pose of a set of poses: the base for joints the features do not carry
//! (joints outside the 15 canonical ones hold their corpus mean rotation).

use super::rotation::Quat;
use super::Pose;

/// Per joint the mean translation and the normalised mean of the rotations (each quaternion
/// flipped into the hemisphere of the first pose's), a good average for rotations that do
/// not spread over more than a half turn. `None` for no poses or poses of unequal size.
pub fn mean_pose<'a>(poses: impl IntoIterator<Item = &'a Pose>) -> Option<Pose> {
    let mut iter = poses.into_iter();
    let first = iter.next()?;
    let n = first.rotations.len();
    let reference = first.rotations.clone();
    let mut translations: Vec<[f64; 3]> = first.translations.clone();
    let mut sums: Vec<Quat> = first.rotations.clone();
    let mut count = 1.0;
    for pose in iter {
        if pose.rotations.len() != n || pose.translations.len() != translations.len() {
            return None;
        }
        for (sum, t) in translations.iter_mut().zip(&pose.translations) {
            for k in 0..3 {
                sum[k] += t[k];
            }
        }
        for ((sum, q), r) in sums.iter_mut().zip(&pose.rotations).zip(&reference) {
            let q = if q.dot(*r) < 0.0 { -*q } else { *q };
            *sum = Quat::new(sum.w + q.w, sum.x + q.x, sum.y + q.y, sum.z + q.z);
        }
        count += 1.0;
    }
    Some(Pose {
        translations: translations
            .into_iter()
            .map(|t| t.map(|v| v / count))
            .collect(),
        rotations: sums.into_iter().map(Quat::normalize).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::rotation::Axis;

    fn pose(deg: f64, x: f64) -> Pose {
        Pose {
            translations: vec![[x, 1.0, 0.0]],
            rotations: vec![Quat::about(Axis::Z, deg)],
        }
    }

    #[test]
    fn mean_of_symmetric_rotations_and_translations() {
        let poses = [pose(10.0, 0.0), pose(30.0, 2.0), pose(20.0, 4.0)];
        let m = mean_pose(&poses).unwrap();
        assert_eq!(m.translations[0], [2.0, 1.0, 0.0]);
        assert!(m.rotations[0].angle_between(Quat::about(Axis::Z, 20.0)) < 1e-9);
    }

    #[test]
    fn sign_flipped_quaternions_average_as_rotations() {
        let mut b = pose(30.0, 0.0);
        b.rotations[0] = -b.rotations[0];
        let m = mean_pose(&[pose(10.0, 0.0), b]).unwrap();
        assert!(m.rotations[0].angle_between(Quat::about(Axis::Z, 20.0)) < 1e-9);
    }

    #[test]
    fn empty_or_ragged_is_none() {
        assert!(mean_pose(&[]).is_none());
        let mut b = pose(0.0, 0.0);
        b.rotations.push(Quat::IDENTITY);
        assert!(mean_pose(&[pose(0.0, 0.0), b]).is_none());
    }
}
