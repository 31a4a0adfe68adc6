//! The corpus mean pose, accumulated take by take (the same average as
//! [`crate::motion::mean_pose`], without holding every pose of the corpus).

use crate::motion::{Pose, Quat};

#[derive(Debug, Default)]
pub struct MeanPose {
    reference: Vec<Quat>,
    translations: Vec<[f64; 3]>,
    rotations: Vec<Quat>,
    count: f64,
}

impl MeanPose {
    /// Adds poses; each quaternion is flipped into the hemisphere of the first pose's.
    pub fn add<'a>(&mut self, poses: impl IntoIterator<Item = &'a Pose>) {
        for pose in poses {
            if self.count == 0.0 {
                self.reference = pose.rotations.clone();
                self.translations = vec![[0.0; 3]; pose.translations.len()];
                self.rotations = vec![Quat::new(0.0, 0.0, 0.0, 0.0); pose.rotations.len()];
            }
            for (sum, t) in self.translations.iter_mut().zip(&pose.translations) {
                for k in 0..3 {
                    sum[k] += t[k];
                }
            }
            for ((sum, q), r) in self
                .rotations
                .iter_mut()
                .zip(&pose.rotations)
                .zip(&self.reference)
            {
                let q = if q.dot(*r) < 0.0 { -*q } else { *q };
                *sum = Quat::new(sum.w + q.w, sum.x + q.x, sum.y + q.y, sum.z + q.z);
            }
            self.count += 1.0;
        }
    }

    pub fn finish(&self) -> Option<Pose> {
        (self.count > 0.0).then(|| Pose {
            translations: self
                .translations
                .iter()
                .map(|t| t.map(|v| v / self.count))
                .collect(),
            rotations: self.rotations.iter().map(|q| q.normalize()).collect(),
        })
    }
}
