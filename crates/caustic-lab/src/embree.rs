//! Embree 3 as a yardstick for caustic's ray-tracing kernel: the same triangles, traced ray
//! by ray (`rtcIntersect1`, `rtcOccluded1`), so that `cargo bench --bench bvh --features
//! embree` times both on the same rays. Only with the `embree` feature, which links the
//! system library (`apt-get install libembree-dev`: Debian 12 ships Embree 3.13.5).
//!
//! The bindings are the dozen entry points this needs, declared from Embree 3's
//! `rtcore_*.h` headers (the structures with `RTC_MAX_INSTANCE_LEVEL_COUNT` 1 and
//! `RTC_MIN_WIDTH` 0, Embree's defaults and Debian's build).

use caustic_core::accel::Shape;
use caustic_core::geometry::Ray;
use std::ffi::c_void;

#[repr(C)]
struct RtcRay {
    org: [f32; 3],
    tnear: f32,
    dir: [f32; 3],
    time: f32,
    tfar: f32,
    mask: u32,
    id: u32,
    flags: u32,
}

#[repr(C)]
struct RtcHit {
    ng: [f32; 3],
    u: f32,
    v: f32,
    prim_id: u32,
    geom_id: u32,
    inst_id: [u32; 1],
}

#[repr(C, align(16))]
struct RtcRayHit {
    ray: RtcRay,
    hit: RtcHit,
}

/// Embree 3's `RTCIntersectContext`; `rtcInitIntersectContext` is inline in the header,
/// so [`context`] does its work.
#[repr(C)]
struct RtcIntersectContext {
    flags: u32,
    filter: *const c_void,
    inst_id: [u32; 1],
}

/// Aligned to 16 bytes for `rtcOccluded1`.
#[repr(C, align(16))]
struct AlignedRay(RtcRay);

const INVALID_ID: u32 = u32::MAX;
const GEOMETRY_TYPE_TRIANGLE: u32 = 0;
const BUFFER_TYPE_INDEX: u32 = 0;
const BUFFER_TYPE_VERTEX: u32 = 1;
const FORMAT_UINT3: u32 = 0x5003;
const FORMAT_FLOAT3: u32 = 0x9003;
const ERROR_NONE: u32 = 0;
const BUILD_QUALITY_HIGH: u32 = 2;

#[link(name = "embree3")]
unsafe extern "C" {
    fn rtcNewDevice(config: *const i8) -> *mut c_void;
    fn rtcReleaseDevice(device: *mut c_void);
    fn rtcGetDeviceError(device: *mut c_void) -> u32;
    fn rtcNewScene(device: *mut c_void) -> *mut c_void;
    fn rtcReleaseScene(scene: *mut c_void);
    fn rtcCommitScene(scene: *mut c_void);
    fn rtcSetSceneBuildQuality(scene: *mut c_void, quality: u32);
    fn rtcNewGeometry(device: *mut c_void, kind: u32) -> *mut c_void;
    fn rtcSetNewGeometryBuffer(
        geometry: *mut c_void,
        kind: u32,
        slot: u32,
        format: u32,
        byte_stride: usize,
        count: usize,
    ) -> *mut c_void;
    fn rtcCommitGeometry(geometry: *mut c_void);
    fn rtcAttachGeometry(scene: *mut c_void, geometry: *mut c_void) -> u32;
    fn rtcReleaseGeometry(geometry: *mut c_void);
    fn rtcIntersect1(scene: *mut c_void, context: *mut RtcIntersectContext, ray: *mut RtcRayHit);
    fn rtcOccluded1(scene: *mut c_void, context: *mut RtcIntersectContext, ray: *mut AlignedRay);
}

fn context() -> RtcIntersectContext {
    RtcIntersectContext {
        flags: 0, // incoherent rays
        filter: std::ptr::null(),
        inst_id: [INVALID_ID],
    }
}

fn rtc_ray(ray: &Ray) -> RtcRay {
    RtcRay {
        org: ray.origin.to_array(),
        tnear: 0.0,
        dir: ray.dir.to_array(),
        time: 0.0,
        tfar: ray.t_max,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

/// The triangles of a scene in an Embree scene of one triangle mesh, built at Embree's
/// high quality (its best BVH for tracing; the yardstick in its best configuration).
pub struct EmbreeScene {
    device: *mut c_void,
    scene: *mut c_void,
}

// Embree scenes may be traced from any thread once committed.
unsafe impl Send for EmbreeScene {}
unsafe impl Sync for EmbreeScene {}

impl EmbreeScene {
    /// A scene of `shapes`, which must all be triangles (so that Embree's triangle `i` is
    /// caustic's primitive `i`). `None` if one is a sphere or Embree reports an error.
    pub fn new(shapes: &[Shape]) -> Option<EmbreeScene> {
        let mut corners: Vec<[f32; 3]> = Vec::with_capacity(3 * shapes.len());
        for shape in shapes {
            let Shape::Triangle(t) = shape else {
                return None;
            };
            corners.extend(t.p.map(|v| v.to_array()));
        }
        let triangles = corners.len() / 3;
        // SAFETY: the buffers Embree allocates are written within the sizes asked for, and
        // every object is released once (here or in `drop`).
        unsafe {
            let device = rtcNewDevice(std::ptr::null());
            if device.is_null() {
                return None;
            }
            let scene = EmbreeScene {
                device,
                scene: rtcNewScene(device),
            };
            let geometry = rtcNewGeometry(device, GEOMETRY_TYPE_TRIANGLE);
            let vertices = rtcSetNewGeometryBuffer(
                geometry,
                BUFFER_TYPE_VERTEX,
                0,
                FORMAT_FLOAT3,
                12,
                corners.len(),
            ) as *mut [f32; 3];
            let indices = rtcSetNewGeometryBuffer(
                geometry,
                BUFFER_TYPE_INDEX,
                0,
                FORMAT_UINT3,
                12,
                triangles,
            ) as *mut [u32; 3];
            if vertices.is_null() || indices.is_null() {
                rtcReleaseGeometry(geometry);
                return None;
            }
            std::ptr::copy_nonoverlapping(corners.as_ptr(), vertices, corners.len());
            for i in 0..triangles {
                let first = 3 * i as u32;
                *indices.add(i) = [first, first + 1, first + 2];
            }
            rtcCommitGeometry(geometry);
            rtcAttachGeometry(scene.scene, geometry);
            rtcReleaseGeometry(geometry);
            rtcSetSceneBuildQuality(scene.scene, BUILD_QUALITY_HIGH);
            rtcCommitScene(scene.scene);
            (rtcGetDeviceError(device) == ERROR_NONE).then_some(scene)
        }
    }

    /// The nearest hit in `[0, ray.t_max]`: its distance and triangle.
    pub fn closest_hit(&self, ray: &Ray) -> Option<(f32, u32)> {
        let mut rh = RtcRayHit {
            ray: rtc_ray(ray),
            hit: RtcHit {
                ng: [0.0; 3],
                u: 0.0,
                v: 0.0,
                prim_id: INVALID_ID,
                geom_id: INVALID_ID,
                inst_id: [INVALID_ID],
            },
        };
        let mut ctx = context();
        // SAFETY: a committed scene, an initialised context and an aligned ray-hit.
        unsafe { rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        (rh.hit.geom_id != INVALID_ID).then_some((rh.ray.tfar, rh.hit.prim_id))
    }

    /// True if anything lies on the segment `[0, ray.t_max]`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let mut r = AlignedRay(rtc_ray(ray));
        let mut ctx = context();
        // SAFETY: as in `closest_hit`.
        unsafe { rtcOccluded1(self.scene, &mut ctx, &mut r) };
        r.0.tfar == f32::NEG_INFINITY
    }
}

impl Drop for EmbreeScene {
    fn drop(&mut self) {
        // SAFETY: both were created by `new` and are released once.
        unsafe {
            rtcReleaseScene(self.scene);
            rtcReleaseDevice(self.device);
        }
    }
}
