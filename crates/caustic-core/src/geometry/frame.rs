//! Orthonormal frames around a direction (Duff et al. 2017, "Building an orthonormal
//! basis, revisited": branchless and continuous except at one sign flip).

use glam::Vec3A;

/// An orthonormal basis (s, t, n); `n` is the axis (a normal or a lobe axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3A,
    /// Second tangent.
    pub t: Vec3A,
    /// The axis.
    pub n: Vec3A,
}

impl Frame {
    /// A frame whose third axis is the unit vector `n`.
    #[inline]
    pub fn from_normal(n: Vec3A) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3A::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// World direction to local coordinates (z along `n`).
    #[inline]
    pub fn to_local(&self, v: Vec3A) -> Vec3A {
        Vec3A::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local coordinates to a world direction.
    #[inline]
    pub fn to_world(&self, v: Vec3A) -> Vec3A {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_for_many_normals() {
        for i in 0..2000 {
            let n = crate::sampling::spherical_fibonacci(i, 2000);
            let f = Frame::from_normal(n);
            for (a, b) in [(f.s, f.t), (f.s, f.n), (f.t, f.n)] {
                assert!(a.dot(b).abs() < 1e-5, "not orthogonal for n = {n}");
            }
            for v in [f.s, f.t] {
                assert!((v.length() - 1.0).abs() < 1e-5);
            }
            let w = Vec3A::new(0.3, -0.5, 0.8);
            assert!((f.to_world(f.to_local(w)) - w).length() < 1e-5);
        }
    }
}
