//! The light BVH (`light::LightBvh`): its pmf sums to one at every point, `choose` draws
//! lights as often as `pmf` says (chi-square), a light gets probability zero only where it
//! sends nothing (against brute-force light samples), and a scene lit by thousands of
//! small emissive triangles renders to the same image mean with the tree as with the
//! power pick, with less per-pixel variance.

mod common;

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, LightSamplerKind, MeshDesc, SceneDesc, ShapeDesc};
use caustic_core::film::Film;
use caustic_core::geometry::{Sphere, Triangle};
use caustic_core::integrator::Integrator;
use caustic_core::light::{Light, LightBvh};
use caustic_core::material::{Bsdf, Material};
use caustic_core::render::{RenderRequest, render};
use caustic_core::sampling::mix64;
use caustic_core::world::Scene;
use glam::{Vec2, Vec3, Vec3A};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// splitmix64 numbers, independent of the renderer's sampler.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(mix64(seed ^ 0x5851_f42d_4c95_7f2d))
    }
    fn f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (mix64(self.0) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
    fn point(&mut self, half: f32) -> Vec3A {
        Vec3A::new(
            self.range(-half, half),
            self.range(-half, half),
            self.range(-half, half),
        )
    }
    fn unit(&mut self) -> Vec3A {
        loop {
            let v = self.point(1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

/// A few hundred lights of every kind with a position, scattered through a box of
/// half-size 4, with a directional light beside them.
fn mixed_lights(rng: &mut Rng) -> Vec<Light> {
    let mut lights = Vec::new();
    for k in 0..300 {
        let c = rng.point(4.0);
        let color = Color::new(
            rng.range(0.1, 5.0),
            rng.range(0.1, 5.0),
            rng.range(0.1, 5.0),
        );
        let light = match k % 5 {
            0 | 1 => {
                let s = rng.range(0.05, 0.6);
                Light::Triangle {
                    tri: Triangle {
                        p: [c + rng.unit() * s, c + rng.unit() * s, c + rng.unit() * s],
                    },
                    emission: color,
                    two_sided: k % 5 == 1,
                    prim: k,
                }
            }
            2 => Light::Point {
                position: c,
                intensity: color,
            },
            3 => {
                let cos_outer = rng.range(-0.5, 0.9);
                Light::Spot {
                    position: c,
                    direction: rng.unit(),
                    intensity: color,
                    cos_inner: cos_outer + (1.0 - cos_outer) * rng.f32(),
                    cos_outer,
                }
            }
            _ => Light::Sphere {
                sphere: Sphere {
                    center: c,
                    radius: rng.range(0.02, 0.3),
                },
                emission: color,
                two_sided: false,
                prim: k,
            },
        };
        lights.push(light);
    }
    lights.push(Light::Directional {
        direction: Vec3A::new(0.2, -1.0, 0.1).normalize(),
        irradiance: Color::splat(1.0),
        scene_radius: 8.0,
        scene_center: Vec3A::ZERO,
    });
    lights
}

/// A shading point: a position and a unit normal, or a zero normal (a point in a medium).
fn shading_point(rng: &mut Rng, k: usize) -> (Vec3A, Vec3A) {
    let n = if k % 4 == 3 { Vec3A::ZERO } else { rng.unit() };
    (rng.point(5.0), n)
}

#[test]
fn pmf_sums_to_one_at_every_point_and_matches_what_choose_returns() {
    let mut rng = Rng::new(1);
    let lights = mixed_lights(&mut rng);
    let bvh = LightBvh::new(&lights);
    assert_eq!(bvh.tree_lights(), lights.len() - 1);
    for k in 0..200 {
        let (p, n) = shading_point(&mut rng, k);
        let sum: f64 = (0..lights.len()).map(|l| bvh.pmf(p, n, l) as f64).sum();
        assert!((sum - 1.0).abs() < 1e-4, "point {k}: pmf sums to {sum}");
        for _ in 0..50 {
            let u = rng.f32();
            let (light, pmf) = bvh.choose(p, n, u).expect("some light reaches every point");
            assert!(pmf > 0.0);
            assert_eq!(
                pmf.to_bits(),
                bvh.pmf(p, n, light).to_bits(),
                "point {k}, light {light}: choose and pmf disagree"
            );
        }
    }
}

/// Pools cells of expected count below 5 (smallest first) and returns the p-value of the
/// chi-square statistic.
fn chi_square_p(observed: &[u64], expected: &[f64]) -> f64 {
    let mut cells: Vec<(f64, f64)> = expected
        .iter()
        .zip(observed)
        .map(|(&e, &o)| (e, o as f64))
        .collect();
    cells.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut pooled = Vec::new();
    let (mut e_acc, mut o_acc) = (0.0, 0.0);
    for (e, o) in cells {
        e_acc += e;
        o_acc += o;
        if e_acc >= 5.0 {
            pooled.push((e_acc, o_acc));
            (e_acc, o_acc) = (0.0, 0.0);
        }
    }
    if let Some(last) = pooled.last_mut() {
        last.0 += e_acc;
        last.1 += o_acc;
    }
    let stat: f64 = pooled.iter().map(|(e, o)| (o - e) * (o - e) / e).sum();
    let dof = (pooled.len() - 1) as f64;
    ChiSquared::new(dof).unwrap().sf(stat)
}

#[test]
fn choose_draws_lights_as_often_as_pmf_says() {
    let mut rng = Rng::new(2);
    let lights = mixed_lights(&mut rng);
    let bvh = LightBvh::new(&lights);
    let draws = 200_000u64;
    let points = 4;
    for k in 0..points {
        let (p, n) = shading_point(&mut rng, k);
        let mut counts = vec![0u64; lights.len()];
        for _ in 0..draws {
            let (light, _) = bvh.choose(p, n, rng.f32()).unwrap();
            counts[light] += 1;
        }
        let expected: Vec<f64> = (0..lights.len())
            .map(|l| bvh.pmf(p, n, l) as f64 * draws as f64)
            .collect();
        let p_value = chi_square_p(&counts, &expected);
        // Four tests at 1e-3 each (Bonferroni).
        assert!(p_value > 1e-3 / points as f64, "point {k}: p = {p_value}");
        // The test has the power to fail: the power pick's pmf, which the tree departs
        // from, is rejected.
        let total: f64 = lights.iter().map(|l| l.power().element_sum() as f64).sum();
        let power: Vec<f64> = lights
            .iter()
            .map(|l| l.power().element_sum() as f64 / total * draws as f64)
            .collect();
        assert!(chi_square_p(&counts, &power) < 1e-6);
    }
}

/// A brute-force measure of what `light` sends to `(p, n)`: the mean over a grid of light
/// samples of the radiance's luminance times the receiver's |cos| over the sample's pdf.
fn brute_force(light: &Light, p: Vec3A, n: Vec3A) -> f64 {
    let m = 24;
    let mut sum = 0.0;
    for i in 0..m {
        for j in 0..m {
            let u = Vec2::new((i as f32 + 0.5) / m as f32, (j as f32 + 0.5) / m as f32);
            let Some(ls) = light.sample_li(p, u) else {
                continue;
            };
            if ls.pdf <= 0.0 {
                continue;
            }
            let cos = if n == Vec3A::ZERO {
                1.0
            } else {
                ls.wi.dot(n).abs()
            };
            sum += (ls.radiance.element_sum() * cos / ls.pdf) as f64;
        }
    }
    sum / (m * m) as f64
}

#[test]
fn a_light_gets_probability_zero_only_where_it_sends_nothing() {
    let mut rng = Rng::new(3);
    let lights = mixed_lights(&mut rng);
    let bvh = LightBvh::new(&lights);
    let (mut zeros, mut contributing) = (0, 0);
    for k in 0..60 {
        let (p, n) = shading_point(&mut rng, k);
        let brute: Vec<f64> = lights.iter().map(|l| brute_force(l, p, n)).collect();
        let largest = brute.iter().cloned().fold(0.0, f64::max);
        for (l, &b) in brute.iter().enumerate() {
            if bvh.pmf(p, n, l) == 0.0 {
                zeros += 1;
                // Nothing, or next to nothing (a sliver seen at a grazing angle).
                assert!(
                    b <= 1e-6 * largest,
                    "point {k}: light {l} ({:?}) has pmf 0 but sends {b} (largest {largest})",
                    lights[l]
                );
            } else if b > 0.0 {
                contributing += 1;
            }
        }
    }
    // Not vacuous: one-sided triangles and spots facing away get zero at many points.
    assert!(zeros > 500, "only {zeros} zero pmfs");
    assert!(contributing > 5000);
}

#[test]
fn one_light_is_chosen_with_probability_one_wherever_it_can_reach() {
    let tri = Triangle {
        p: [Vec3A::ZERO, Vec3A::X, Vec3A::Y],
    };
    let light = Light::Triangle {
        tri,
        emission: Color::ONE,
        two_sided: false,
        prim: 0,
    };
    let bvh = LightBvh::new(std::slice::from_ref(&light));
    // In front (+z) it is chosen with pmf 1; behind a one-sided triangle, never.
    let front = Vec3A::new(0.2, 0.2, 1.0);
    assert_eq!(bvh.choose(front, Vec3A::ZERO, 0.7), Some((0, 1.0)));
    assert_eq!(bvh.pmf(front, -Vec3A::Z, 0), 1.0);
    let behind = Vec3A::new(0.2, 0.2, -1.0);
    assert_eq!(bvh.choose(behind, Vec3A::ZERO, 0.7), None);
    assert_eq!(bvh.pmf(behind, Vec3A::Z, 0), 0.0);
    assert_eq!(brute_force(&light, behind, Vec3A::Z), 0.0);
}

/// A floor of side 8 under a grid of `grid` x `grid` small emitting squares (two triangles
/// each) one unit above it, facing down, seen from above at an angle.
fn emitter_grid_scene(grid: u32, width: u32, height: u32) -> SceneDesc {
    let mut light = Material::new("light", Bsdf::BLACK);
    light.emission = Color::new(40.0, 30.0, 20.0);
    let materials = vec![common::diffuse("white", [0.6, 0.6, 0.6]), light];
    let mut mesh = MeshDesc::default();
    let (half, size) = (4.0, 0.04);
    for i in 0..grid {
        for j in 0..grid {
            let x = -half + (i as f32 + 0.5) * 2.0 * half / grid as f32;
            let z = -half + (j as f32 + 0.5) * 2.0 * half / grid as f32;
            let base = mesh.positions.len() as u32;
            // Wound so that the normal points down (-y).
            mesh.positions.extend([
                Vec3::new(x, 1.0, z),
                Vec3::new(x + size, 1.0, z),
                Vec3::new(x + size, 1.0, z + size),
                Vec3::new(x, 1.0, z + size),
            ]);
            mesh.indices.push([base, base + 1, base + 2]);
            mesh.indices.push([base, base + 2, base + 3]);
        }
    }
    let objects = vec![
        common::object(
            "floor",
            common::quad(
                [
                    [-half, 0., -half],
                    [half, 0., -half],
                    [half, 0., half],
                    [-half, 0., half],
                ],
                [0., 1., 0.],
            ),
            0,
        ),
        common::object("emitters", ShapeDesc::Mesh(mesh), 1),
    ];
    let mut desc = SceneDesc {
        camera: caustic_core::desc::CameraDesc {
            eye: Vec3::new(0.0, 3.0, 5.0),
            look_at: Vec3::new(0.0, 0.0, 0.0),
            fov_x_degrees: 60.0,
            width,
            height,
            ..Default::default()
        },
        materials,
        objects,
        ..Default::default()
    };
    desc.render.integrator = IntegratorKind::Path;
    desc.render.path.max_depth = Some(2);
    desc
}

fn render_with(desc: &SceneDesc, sampler: LightSamplerKind, spp: u32, seed: u64) -> Film {
    let mut desc = desc.clone();
    desc.render.light_sampler = sampler;
    let scene = Scene::build(&desc);
    assert_eq!(scene.uses_light_bvh(), sampler == LightSamplerKind::Bvh);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: Some(2),
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    film
}

fn pixels(film: &Film) -> Vec<[f64; 3]> {
    (0..film.height())
        .flat_map(|y| (0..film.width()).map(move |x| film.pixel_f64(x, y)))
        .collect()
}

/// Mean over pixels of the variance of one pixel's estimate, from two renders of
/// independent seeds: E[(a - b)^2] / 2, the channels averaged.
fn pixel_variance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>() / 3.0)
        .sum();
    sum / (2.0 * a.len() as f64)
}

#[test]
fn an_emitter_grid_renders_the_same_mean_with_the_tree_and_with_less_variance() {
    // 2048 emissive triangles.
    let desc = emitter_grid_scene(32, 40, 30);
    let spp = 8;
    let bvh = [1, 2].map(|seed| pixels(&render_with(&desc, LightSamplerKind::Bvh, spp, seed)));
    let power = [1, 2].map(|seed| pixels(&render_with(&desc, LightSamplerKind::Power, spp, seed)));
    // Per pixel, the difference of the two estimates has mean zero if both are unbiased;
    // pixels are independent, so the spread of the differences gives the SE of their mean.
    for c in 0..3 {
        let d: Vec<f64> = bvh
            .iter()
            .zip(&power)
            .flat_map(|(b, p)| b.iter().zip(p).map(move |(b, p)| b[c] - p[c]))
            .collect();
        let n = d.len() as f64;
        let mean = d.iter().sum::<f64>() / n;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let se = (var / n).sqrt();
        let level = bvh.iter().flatten().map(|p| p[c]).sum::<f64>() / n;
        assert!(level > 0.05, "channel {c}: the floor is lit ({level})");
        assert!(
            mean.abs() < 5.0 * se,
            "channel {c}: bvh - power = {mean} (SE {se}, image mean {level})"
        );
    }
    let v_bvh = pixel_variance(&bvh[0], &bvh[1]);
    let v_power = pixel_variance(&power[0], &power[1]);
    eprintln!("per-pixel variance at {spp} spp: bvh {v_bvh:.4e}, power {v_power:.4e}");
    // Measured 14x lower (5.2e-3 against 7.6e-2); a factor of 4 leaves room for seeds.
    assert!(
        4.0 * v_bvh < v_power,
        "bvh {v_bvh} is not well below power {v_power}"
    );
}

#[test]
fn auto_keeps_the_power_pick_for_a_few_lights_and_takes_the_tree_for_many() {
    let mut few = common::cornell(false, 8, 8);
    assert_eq!(few.render.light_sampler, LightSamplerKind::Power);
    assert!(!Scene::build(&few).uses_light_bvh());
    few.render.light_sampler = LightSamplerKind::Auto;
    assert!(!Scene::build(&few).uses_light_bvh());
    let mut many = emitter_grid_scene(4, 8, 8);
    assert!(!Scene::build(&many).uses_light_bvh());
    many.render.light_sampler = LightSamplerKind::Auto;
    assert!(Scene::build(&many).uses_light_bvh());
    let mut forced = few.clone();
    forced.render.light_sampler = LightSamplerKind::Bvh;
    assert!(Scene::build(&forced).uses_light_bvh());
}

#[test]
fn lights_over_many_scales_give_an_unbalanced_tree_whose_pmf_still_sums_to_one() {
    // Point lights ever farther apart, each brighter than the last: the cost-based split
    // peels off the farthest few at every level, a chain rather than a balanced tree.
    let lights: Vec<Light> = (0..200)
        .map(|k| Light::Point {
            position: Vec3A::new(1.2f32.powi(k), 0.0, 0.0),
            intensity: Color::splat(1.3f32.powi(k).min(1e30)),
        })
        .collect();
    let bvh = LightBvh::new(&lights);
    let mut rng = Rng::new(4);
    for k in 0..20 {
        let p = Vec3A::new(rng.range(-10.0, 1e4), rng.range(-5.0, 5.0), 1.0);
        let n = if k % 2 == 0 { Vec3A::Y } else { Vec3A::ZERO };
        let sum: f64 = (0..lights.len()).map(|l| bvh.pmf(p, n, l) as f64).sum();
        assert!((sum - 1.0).abs() < 1e-4, "point {k}: pmf sums to {sum}");
        for _ in 0..100 {
            let (light, pmf) = bvh.choose(p, n, rng.f32()).unwrap();
            assert_eq!(pmf.to_bits(), bvh.pmf(p, n, light).to_bits());
        }
    }
}
