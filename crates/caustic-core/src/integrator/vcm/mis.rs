//! The MIS weights of vertex connection and merging, computed recursively along each
//! subpath (Georgiev, "Implementing Vertex Connection and Merging", tech. report 2012,
//! sec. 4-6; the quantities of SmallVCM's `dVCM`, `dVC` and `dVM`, here written anew).
//!
//! Every vertex of a subpath carries three numbers from which the weight of any strategy
//! that ends the subpath there follows in O(1): [`SubpathMis`]. The heuristic is the power
//! heuristic ([`mis`]: each density ratio squared). Densities are solid-angle densities of
//! directions and cosines are taken about the geometric normal (the measure change to
//! area); the weights of all strategies that can make a path then sum to one (tested in
//! `tests/vcm.rs` on random paths, merging on and off).
//!
//! Russian roulette is left out of the densities: the weights still sum to one (they are a
//! partition of unity over the same strategies), so the estimate stays unbiased.

/// The heuristic applied to a density (ratio): the power heuristic, exponent 2.
#[inline]
pub fn mis(x: f32) -> f32 {
    x * x
}

/// The per-pass constants of the weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MisFactors {
    /// `mis(eta)` when merging is on, else 0 (`eta = pi r^2 n_light`: how much a merge
    /// counts against a connection).
    pub vm: f32,
    /// `mis(1 / eta)` when merging is on, else 0.
    pub vc: f32,
    /// Light paths per pass (the light-tracing strategy takes that many samples per pixel).
    pub n_light: f32,
}

impl MisFactors {
    /// The factors for `n_light` light paths, merging within `radius` or (`None`) not at
    /// all.
    pub fn new(n_light: f32, radius: Option<f32>) -> MisFactors {
        match radius {
            Some(r) => {
                let eta = std::f32::consts::PI * r * r * n_light;
                MisFactors {
                    vm: mis(eta),
                    vc: mis(1.0 / eta),
                    n_light,
                }
            }
            None => MisFactors {
                vm: 0.0,
                vc: 0.0,
                n_light,
            },
        }
    }
}

/// The recursive MIS quantities at the last vertex of a subpath.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SubpathMis {
    /// dVCM: weights the strategies that end the other subpath at this vertex.
    pub d_vcm: f32,
    /// dVC: the connections further along this subpath.
    pub d_vc: f32,
    /// dVM: the merges further along this subpath.
    pub d_vm: f32,
    /// Whether the vertex lies in a medium ([`SubpathMis::hit_medium`]): no cosines, and
    /// no merging there.
    pub in_medium: bool,
}

impl SubpathMis {
    /// A light subpath leaving its light: the ray's density `emission_pdf_w` (choice of
    /// light, area density of the point, solid-angle density of the direction),
    /// `direct_pdf_a` the area density with which light sampling at the first hit picks
    /// the point (choice of light included; 1 for delta-position lights), `cos_light` the
    /// cosine at the light (1 for point and directional lights). `delta`: a light that
    /// no ray can hit (point, spot, directional).
    #[inline]
    pub fn light(
        emission_pdf_w: f32,
        direct_pdf_a: f32,
        cos_light: f32,
        delta: bool,
        f: &MisFactors,
    ) -> SubpathMis {
        let d_vc = if delta {
            0.0
        } else {
            mis(cos_light / emission_pdf_w)
        };
        SubpathMis {
            d_vcm: mis(direct_pdf_a / emission_pdf_w),
            d_vc,
            d_vm: d_vc * f.vc,
            in_medium: false,
        }
    }

    /// A camera subpath leaving the pinhole in a direction of density `camera_pdf_w`
    /// ([`crate::camera::Camera::pixel_pdf_w`]).
    #[inline]
    pub fn camera(camera_pdf_w: f32, f: &MisFactors) -> SubpathMis {
        SubpathMis {
            d_vcm: mis(f.n_light / camera_pdf_w),
            d_vc: 0.0,
            d_vm: 0.0,
            in_medium: false,
        }
    }

    /// The subpath reached its next vertex across `dist2` (squared distance), arriving at
    /// cosine `cos_in` there. `by_distance` is false only for the first segment from a
    /// directional light (whose density is per area already).
    #[inline]
    pub fn hit(&mut self, dist2: f32, cos_in: f32, by_distance: bool) {
        if by_distance {
            self.d_vcm *= mis(dist2);
        }
        let c = mis(cos_in);
        self.d_vcm /= c;
        self.d_vc /= c;
        self.d_vm /= c;
        self.in_medium = false;
    }

    /// [`SubpathMis::hit`] at a vertex in a medium: the density converts to volume measure
    /// without a cosine (pbrt-v3's `ConvertDensity`; the free-flight density is left out
    /// by every strategy alike, see [`super::media`]), and the vertex has no merging.
    #[inline]
    pub fn hit_medium(&mut self, dist2: f32, by_distance: bool) {
        if by_distance {
            self.d_vcm *= mis(dist2);
        }
        self.in_medium = true;
    }

    /// `mis(eta)` of merging at this vertex against a connection: zero in a medium, where
    /// no merging is done.
    #[inline]
    fn vm_here(&self, f: &MisFactors) -> f32 {
        if self.in_medium { 0.0 } else { f.vm }
    }

    /// The subpath scattered at its vertex into a direction of density `pdf_fwd`, leaving
    /// at cosine `cos_out`; `pdf_rev` is the density of the reverse (the other subpath's
    /// walk sampling the direction this one came from). `delta`: a specular sample, for
    /// which only the cosine changes (forward and reverse densities cancel).
    #[inline]
    pub fn scatter(
        &mut self,
        cos_out: f32,
        pdf_fwd: f32,
        pdf_rev: f32,
        delta: bool,
        f: &MisFactors,
    ) {
        if delta {
            self.d_vcm = 0.0;
            self.d_vc *= mis(cos_out);
            self.d_vm *= mis(cos_out);
            return;
        }
        let g = mis(cos_out / pdf_fwd);
        let rev = mis(pdf_rev);
        // The merge at this vertex: against the connections (vm) and the later merges
        // (1); a medium vertex has none.
        let merge_here = if self.in_medium { 0.0 } else { 1.0 };
        let d_vc = g * (self.d_vc * rev + self.d_vcm + self.vm_here(f));
        let d_vm = g * (self.d_vm * rev + self.d_vcm * f.vc + merge_here);
        self.d_vc = d_vc;
        self.d_vm = d_vm;
        self.d_vcm = mis(1.0 / pdf_fwd);
    }
}

/// Finite weights only: a weight of `1 / (1 + NaN)` (0 / 0 densities at grazing angles)
/// counts as no contribution.
#[inline]
fn finite(w: f32) -> f32 {
    if w.is_finite() { w } else { 0.0 }
}

/// The weight of a camera subpath (of more than one segment) that hit an emitter: `cam`
/// at the emitter's point, `direct_pdf_a` the area density with which light sampling at
/// the previous vertex picks that point, `emission_pdf_w` the density of the reverse
/// emitted ray (both with the choice of light).
#[inline]
pub fn weight_emission_hit(cam: &SubpathMis, direct_pdf_a: f32, emission_pdf_w: f32) -> f32 {
    let w_camera = mis(direct_pdf_a) * cam.d_vcm + mis(emission_pdf_w) * cam.d_vc;
    finite(1.0 / (1.0 + w_camera))
}

/// The weight of a light sample (next-event estimation) at the camera vertex `cam`:
/// `bsdf_fwd` the density of the camera vertex's BSDF sampling the light direction,
/// `bsdf_rev` that of the reverse; `direct_pdf_w` the light sample's solid-angle density
/// (for delta-position lights the squared distance, for directional lights 1), and
/// `emission_pdf_w` the density of the light emitting the reverse ray (choice of light in
/// both); the cosines at the camera vertex and at the light.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn weight_light_sample(
    cam: &SubpathMis,
    f: &MisFactors,
    bsdf_fwd: f32,
    bsdf_rev: f32,
    direct_pdf_w: f32,
    emission_pdf_w: f32,
    cos_at_vertex: f32,
    cos_at_light: f32,
    delta_light: bool,
) -> f32 {
    let w_light = if delta_light {
        0.0
    } else {
        mis(bsdf_fwd / direct_pdf_w)
    };
    let w_camera = mis(emission_pdf_w * cos_at_vertex / (direct_pdf_w * cos_at_light))
        * (cam.vm_here(f) + cam.d_vcm + cam.d_vc * mis(bsdf_rev));
    finite(1.0 / (w_light + 1.0 + w_camera))
}

/// The weight of connecting the camera vertex `cam` to the light vertex `light`: the
/// area density with which each side's BSDF would have sampled the other vertex
/// (`cam_fwd_a`: the camera vertex's sampling the light vertex) and the solid-angle
/// densities of the reverse samples at each.
#[inline]
pub fn weight_connection(
    cam: &SubpathMis,
    light: &SubpathMis,
    f: &MisFactors,
    cam_fwd_a: f32,
    cam_rev: f32,
    light_fwd_a: f32,
    light_rev: f32,
) -> f32 {
    let w_light = mis(cam_fwd_a) * (light.vm_here(f) + light.d_vcm + light.d_vc * mis(light_rev));
    let w_camera = mis(light_fwd_a) * (cam.vm_here(f) + cam.d_vcm + cam.d_vc * mis(cam_rev));
    finite(1.0 / (w_light + 1.0 + w_camera))
}

/// The weight of light tracing: the light vertex `light` connected to the pinhole,
/// `camera_pdf_a` the area density at the vertex of the camera's pixel ray towards it
/// ([`crate::camera::Camera::pixel_pdf_w`] times cos / dist^2), `light_rev` the density
/// of the vertex's BSDF sampling the direction the light came from, seen from the camera.
#[inline]
pub fn weight_light_tracing(
    light: &SubpathMis,
    f: &MisFactors,
    camera_pdf_a: f32,
    light_rev: f32,
) -> f32 {
    let w_light = mis(camera_pdf_a / f.n_light)
        * (light.vm_here(f) + light.d_vcm + light.d_vc * mis(light_rev));
    finite(1.0 / (1.0 + w_light))
}

/// The weight of merging the light vertex `light` at the camera vertex `cam` (both at the
/// same place): `cam_fwd` the density of the camera vertex's BSDF sampling the direction
/// the light came from, `cam_rev` that of the reverse.
#[inline]
pub fn weight_merge(
    cam: &SubpathMis,
    light: &SubpathMis,
    f: &MisFactors,
    cam_fwd: f32,
    cam_rev: f32,
) -> f32 {
    let w_light = light.d_vcm * f.vc + light.d_vm * mis(cam_fwd);
    let w_camera = cam.d_vcm * f.vc + cam.d_vm * mis(cam_rev);
    finite(1.0 / (w_light + 1.0 + w_camera))
}
