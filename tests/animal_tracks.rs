//! Search-strategy calls on synthetic swim tracks: one seeded generator per strategy, each drawn with
//! several seeds and noise levels in pools of random position and size, must get its strategy back
//! (≥ 90 %) and its spatial/non-spatial side always; calls survive translation, scaling, mirroring and
//! a higher frame rate; malformed tables are refused with the episode named. Hand labels in a lab's
//! own words (a made-up vocabulary over the same generators): read with their sides, refused with
//! file, line and column named, fitted on and scored leave-animals-out, by the library and by
//! `tool classify` / `tool strategy-eval --arena circle`; κ checked against hand-computed values.
//!
//! The generators are caricatures built from the strategies' published descriptions (Garthe et al.
//! 2009; Rtrack's strategy notes), not recorded animals: they check that the rules separate what they
//! claim to separate, not that the thresholds match a human rater.

mod common;
use common::bin;
use mwm_pipe::analysis::animal::{
    classify_track, classify_tracks, AnimalStrategy, Pool, PoolError, TrackError, TrackFeatures,
};
use mwm_pipe::maze::rng::FastRng;
use std::f64::consts::{PI, TAU};

struct Rng(FastRng);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(FastRng::new(seed))
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.next_f64()
    }

    fn sign(&mut self) -> f64 {
        if self.0.next_f64() < 0.5 {
            -1.0
        } else {
            1.0
        }
    }

    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let u = 1.0 - self.0.next_f64();
        let v = self.0.next_f64();
        (-2.0 * u.ln()).sqrt() * (TAU * v).cos()
    }
}

fn polar(r: f64, a: f64) -> [f64; 2] {
    [r * a.cos(), r * a.sin()]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn bearing(from: [f64; 2], to: [f64; 2]) -> f64 {
    (to[1] - from[1]).atan2(to[0] - from[0])
}

fn angle_of(p: [f64; 2]) -> f64 {
    p[1].atan2(p[0])
}

/// A pool of random position and size; the generators work in its unit frame (centre 0, radius 1).
struct Scene {
    center: [f64; 2],
    radius: f64,
    /// Platform centre in the unit frame, 0.4–0.6 R from the centre.
    goal: [f64; 2],
    /// Platform radius in pool radii (a 10 cm platform in a 1.5 m pool is 0.067).
    rho: f64,
}

impl Scene {
    fn new(rng: &mut Rng) -> Self {
        Scene {
            center: [rng.uniform(-200.0, 200.0), rng.uniform(-200.0, 200.0)],
            radius: rng.uniform(50.0, 150.0),
            goal: polar(rng.uniform(0.4, 0.6), rng.uniform(0.0, TAU)),
            rho: rng.uniform(0.06, 0.08),
        }
    }

    fn pool(&self) -> Pool {
        let platform = [
            self.center[0] + self.radius * self.goal[0],
            self.center[1] + self.radius * self.goal[1],
        ];
        Pool::new(self.center, self.radius, platform, self.radius * self.rho).unwrap()
    }

    /// The unit-frame track in pool coordinates, with Gaussian tracking noise of `jitter` pool radii.
    fn world(&self, q: &[[f64; 2]], jitter: f64, rng: &mut Rng) -> Vec<[f64; 2]> {
        q.iter()
            .map(|p| {
                [
                    self.center[0] + self.radius * (p[0] + jitter * rng.normal()),
                    self.center[1] + self.radius * (p[1] + jitter * rng.normal()),
                ]
            })
            .collect()
    }
}

/// A swimmer that records every pose and cannot leave the water.
struct Swim {
    p: [f64; 2],
    track: Vec<[f64; 2]>,
}

impl Swim {
    fn from(p: [f64; 2]) -> Self {
        Swim { p, track: vec![p] }
    }

    fn step(&mut self, heading: f64, speed: f64) {
        let mut p = [
            self.p[0] + speed * heading.cos(),
            self.p[1] + speed * heading.sin(),
        ];
        let r = p[0].hypot(p[1]);
        if r > 0.97 {
            p = [p[0] * 0.97 / r, p[1] * 0.97 / r];
        }
        self.p = p;
        self.track.push(p);
    }

    /// A step that turns away from the platform instead of entering it: for searches that, in these
    /// caricatures, do not find it (an animal that did would stop there).
    fn step_clear_of(&mut self, heading: f64, speed: f64, s: &Scene) {
        let next = [
            self.p[0] + speed * heading.cos(),
            self.p[1] + speed * heading.sin(),
        ];
        if dist(next, s.goal) <= 2.0 * s.rho {
            self.step(bearing(s.goal, self.p), speed);
        } else {
            self.step(heading, speed);
        }
    }

    /// Pursuit of `target` with an AR(1) heading deviation of innovation `sigma` (rad), until within
    /// `within` of it or `max` steps.
    fn pursue(
        &mut self,
        rng: &mut Rng,
        target: [f64; 2],
        speed: f64,
        sigma: f64,
        within: f64,
        max: usize,
    ) {
        let mut dev = 0.0;
        for _ in 0..max {
            if dist(self.p, target) <= within {
                break;
            }
            dev = 0.8 * dev + sigma * rng.normal();
            self.step(bearing(self.p, target) + dev, speed);
        }
    }
}

/// Tracking noise for a noise level in `[0, 1]`: 0.3 % to 1 % of the radius (≈ 2–8 mm in a 1.5 m pool).
fn jitter(noise: f64) -> f64 {
    0.003 + 0.007 * noise
}

fn direct(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let start = polar(0.95, angle_of(s.goal) + rng.uniform(-PI, PI));
    let mut swim = Swim::from(start);
    let speed = rng.uniform(0.02, 0.04);
    swim.pursue(rng, s.goal, speed, 0.03 + 0.07 * noise, 0.5 * s.rho, 2000);
    swim.track
}

fn corrected(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let start = polar(
        0.95,
        angle_of(s.goal) + rng.sign() * rng.uniform(PI / 3.0, PI),
    );
    let mut swim = Swim::from(start);
    let speed = rng.uniform(0.02, 0.04);
    let wrong = bearing(start, s.goal) + rng.sign() * rng.uniform(60f64, 100.0).to_radians();
    let legs = (rng.uniform(0.35, 0.55) / speed) as usize;
    let mut dev = 0.0;
    for _ in 0..legs {
        dev = 0.8 * dev + (0.03 + 0.07 * noise) * rng.normal();
        swim.step(wrong + dev, speed);
    }
    swim.pursue(rng, s.goal, speed, 0.03 + 0.07 * noise, 0.5 * s.rho, 2000);
    swim.track
}

fn directed(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let start = polar(
        0.95,
        angle_of(s.goal) + rng.sign() * rng.uniform(80f64.to_radians(), PI),
    );
    let mut swim = Swim::from(start);
    let speed = rng.uniform(0.02, 0.035);
    // Meanders about the goal bearing, broken by one to three small search loops on the way.
    let sigma = 0.15 + 0.06 * noise;
    let loops = 2 + rng.uniform(0.0, 3.0) as usize;
    let loop_at: Vec<f64> = (0..loops).map(|_| rng.uniform(0.2, 0.85)).collect();
    let d0 = dist(start, s.goal);
    let mut done = vec![false; loops];
    let mut dev = 0.0;
    for _ in 0..2000 {
        if dist(swim.p, s.goal) <= 0.5 * s.rho {
            break;
        }
        let progress = 1.0 - dist(swim.p, s.goal) / d0;
        if let Some(k) = (0..loops).find(|&k| !done[k] && progress >= loop_at[k]) {
            done[k] = true;
            let radius = rng.uniform(0.06, 0.12);
            let dir = rng.sign();
            let mut h = bearing(swim.p, s.goal);
            let turn = speed / radius;
            for _ in 0..(TAU / turn) as usize {
                h += dir * turn;
                swim.step(h, speed);
            }
        }
        dev = 0.9 * dev + sigma * rng.normal();
        swim.step(bearing(swim.p, s.goal) + dev, speed);
    }
    swim.track
}

fn focal(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let start = polar(0.95, angle_of(s.goal) + rng.uniform(-PI / 2.0, PI / 2.0));
    let mut swim = Swim::from(start);
    let approach = rng.uniform(0.025, 0.04);
    swim.pursue(rng, s.goal, approach, 0.1, 0.15, 2000);
    let speed = rng.uniform(0.015, 0.03);
    let steps = rng.uniform(250.0, 400.0) as usize;
    let mut heading = rng.uniform(0.0, TAU);
    // Misses the platform for the first 100 steps, then may find it (the trial ends there).
    for k in 0..steps {
        if k > 100 && dist(swim.p, s.goal) <= s.rho {
            break;
        }
        heading += (0.3 + 0.3 * noise) * rng.normal();
        if dist(swim.p, s.goal) > 0.25 {
            heading = bearing(swim.p, s.goal) + 0.5 * rng.normal();
        }
        if k > 100 {
            swim.step(heading, speed);
        } else {
            swim.step_clear_of(heading, speed, s);
        }
    }
    swim.track
}

fn chaining(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let ring = s.goal[0].hypot(s.goal[1]);
    let dir = rng.sign();
    // A chaining animal goes round: it meets the platform after half a lap to a full lap.
    let ahead = rng.uniform(1.1 * PI, 1.8 * PI);
    let mut a = angle_of(s.goal) - dir * ahead;
    let speed = rng.uniform(0.02, 0.04);
    let mut swim = Swim::from(polar(0.95, a));
    // Joins the ring at a slant, already going round.
    let inward = ((0.95 - ring) / speed).ceil();
    for k in 1..=inward as usize {
        let r = 0.95 - (0.95 - ring) * k as f64 / inward;
        a += dir * 0.4 * speed / r;
        swim.p = polar(r, a);
        swim.track.push(swim.p);
    }
    let sigma = 0.004 + 0.006 * noise;
    let (mut off, mut swept) = (0.0, 0.0);
    while swept < ahead + TAU {
        off = 0.95 * off + sigma * rng.normal();
        let r = ring + off;
        a += dir * speed / r;
        swept += speed / r;
        swim.track.push(polar(r, a));
        swim.p = polar(r, a);
        if dist(swim.p, s.goal) <= s.rho {
            break;
        }
    }
    swim.track
}

fn thigmotaxis(rng: &mut Rng, _s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let mut a = rng.uniform(0.0, TAU);
    let mut dir = rng.sign();
    let speed = rng.uniform(0.02, 0.04);
    let steps = (rng.uniform(1.0, 2.5) * TAU * 0.9 / speed) as usize;
    let sigma = 0.005 + 0.007 * noise;
    let mut off = 0.05;
    let mut track = vec![polar(0.95, a)];
    for _ in 0..steps {
        if rng.uniform(0.0, 1.0) < 0.003 {
            dir = -dir;
        }
        off = (0.95 * off + sigma * rng.normal()).min(0.07);
        let r = 0.9 + off;
        a += dir * speed / r;
        track.push(polar(r, a));
    }
    track
}

fn circling(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let centre = polar(
        rng.uniform(0.3, 0.5),
        angle_of(s.goal) + PI + rng.uniform(-1.0, 1.0),
    );
    let loop_radius = rng.uniform(0.08, 0.15);
    // Loops away from the way to the platform: the centre is more than 40° off the start's bearing
    // to the platform.
    let start = loop {
        let p = polar(0.95, rng.uniform(0.0, TAU));
        let off = (bearing(p, centre) - bearing(p, s.goal) + PI).rem_euclid(TAU) - PI;
        if off.abs() > 40f64.to_radians() {
            break p;
        }
    };
    let mut swim = Swim::from(start);
    let speed = rng.uniform(0.02, 0.035);
    swim.pursue(rng, centre, speed, 0.05, loop_radius, 2000);
    let mut a = bearing(centre, swim.p);
    let dir = rng.sign();
    let loops = rng.uniform(4.0, 7.0);
    let sigma = 0.003 + 0.004 * noise;
    let (mut off, mut swept) = (0.0, 0.0);
    while swept < loops * TAU {
        off = 0.9 * off + sigma * rng.normal();
        let r = loop_radius + off;
        a += dir * speed / r;
        swept += speed / r;
        swim.track
            .push([centre[0] + r * a.cos(), centre[1] + r * a.sin()]);
    }
    swim.track
}

fn scanning(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let region = polar(0.2, angle_of(s.goal) + PI + rng.uniform(-0.5, 0.5));
    let extent = 0.4;
    let start = polar(0.95, angle_of(s.goal) + rng.sign() * PI / 2.0);
    let mut swim = Swim::from(start);
    let speed = rng.uniform(0.02, 0.035);
    swim.pursue(rng, region, speed, 0.05, 0.2, 2000);
    let steps = rng.uniform(400.0, 700.0) as usize;
    let mut heading = rng.uniform(0.0, TAU);
    for _ in 0..steps {
        heading += (0.4 + 0.3 * noise) * rng.normal();
        if dist(swim.p, region) > extent {
            heading = bearing(swim.p, region) + rng.uniform(-1.0, 1.0);
        }
        swim.step_clear_of(heading, speed, s);
    }
    swim.track
}

fn random_path(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let mut swim = Swim::from(polar(0.95, rng.uniform(0.0, TAU)));
    let speed = rng.uniform(0.025, 0.04);
    let steps = rng.uniform(600.0, 900.0) as usize;
    let mut heading = bearing(swim.p, [0.0, 0.0]);
    for _ in 0..steps {
        heading += (0.2 + 0.3 * noise) * rng.normal();
        if swim.p[0].hypot(swim.p[1]) > 0.93 {
            heading = bearing(swim.p, [0.0, 0.0]) + rng.uniform(-1.0, 1.0);
        }
        swim.step_clear_of(heading, speed, s);
    }
    swim.track
}

/// A start at least 0.3 R from the platform edge, where an animal that does not swim stays off it.
fn away_from_platform(rng: &mut Rng, s: &Scene) -> [f64; 2] {
    loop {
        let p = polar(rng.uniform(0.3, 0.9), rng.uniform(0.0, TAU));
        if dist(p, s.goal) > s.rho + 0.3 {
            return p;
        }
    }
}

/// Floats in place with a slow drift.
fn floating(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let mut p = away_from_platform(rng, s);
    let mut track = vec![p];
    for _ in 0..300 {
        let drift = 0.0005 + 0.001 * noise;
        p = [p[0] + drift * rng.normal(), p[1] + drift * rng.normal()];
        track.push(p);
    }
    track
}

/// As an RL agent that mostly turns on the spot or pushes against the wall: exactly still, with a
/// forward move (away from the platform) every few steps, more often at higher noise, so it does leave
/// its start.
fn stuck(rng: &mut Rng, s: &Scene, noise: f64) -> Vec<[f64; 2]> {
    let mut p = away_from_platform(rng, s);
    let heading = bearing(s.goal, p) + rng.uniform(-0.5, 0.5);
    let every = if noise > 0.5 { 8 } else { 15 };
    let mut track = vec![p];
    for k in 1..300 {
        if k % every == 0 && p[0].hypot(p[1]) < 0.9 {
            p = [p[0] + 0.02 * heading.cos(), p[1] + 0.02 * heading.sin()];
        }
        track.push(p);
    }
    track
}

type Generator = fn(&mut Rng, &Scene, f64) -> Vec<[f64; 2]>;

/// A generator, the strategy it draws, and whether tracking noise is added (not for an agent whose
/// positions are exact).
struct Case {
    expected: AnimalStrategy,
    name: &'static str,
    generator: Generator,
    tracked: bool,
}

const fn case(
    expected: AnimalStrategy,
    name: &'static str,
    generator: Generator,
    tracked: bool,
) -> Case {
    Case {
        expected,
        name,
        generator,
        tracked,
    }
}

const CASES: [Case; 11] = [
    case(AnimalStrategy::DirectPath, "direct", direct, true),
    case(
        AnimalStrategy::CorrectedSearch,
        "corrected",
        corrected,
        true,
    ),
    case(AnimalStrategy::DirectedSearch, "directed", directed, true),
    case(AnimalStrategy::FocalSearch, "focal", focal, true),
    case(AnimalStrategy::Chaining, "chaining", chaining, true),
    case(
        AnimalStrategy::Thigmotaxis,
        "thigmotaxis",
        thigmotaxis,
        true,
    ),
    case(AnimalStrategy::Circling, "circling", circling, true),
    case(AnimalStrategy::Scanning, "scanning", scanning, true),
    case(AnimalStrategy::RandomPath, "random", random_path, true),
    case(AnimalStrategy::Immobile, "floating", floating, true),
    case(AnimalStrategy::Immobile, "stuck", stuck, false),
];

const NOISE_LEVELS: [f64; 3] = [0.0, 0.5, 1.0];
const SEEDS: u64 = 12;

/// One generated track: its scene and its poses in pool coordinates.
fn generate(case: &Case, seed: u64, noise: f64) -> (Scene, Vec<[f64; 2]>) {
    let mut rng = Rng::new(seed);
    let scene = Scene::new(&mut rng);
    let q = (case.generator)(&mut rng, &scene, noise);
    let j = if case.tracked { jitter(noise) } else { 0.0 };
    let track = scene.world(&q, j, &mut rng);
    (scene, track)
}

type Getter = fn(&TrackFeatures) -> f64;

/// Features whose range over each case's tracks the accuracy report prints (min, median, max).
const SUMMARY: [(&str, Getter); 15] = [
    ("path_efficiency", |f| f.path_efficiency),
    ("mean_heading_err", |f| f.mean_heading_error),
    ("corridor_fraction", |f| f.corridor_fraction),
    ("initial_heading_err", |f| f.initial_heading_error),
    ("approach_efficiency", |f| f.approach_efficiency),
    ("mean_dist_platform", |f| f.mean_dist_platform),
    ("mean_dist_centroid", |f| f.mean_dist_centroid),
    ("mean_dist_center", |f| f.mean_dist_center),
    ("annulus_fraction", |f| f.annulus_fraction),
    ("angular_sweep", |f| f.angular_sweep),
    ("wall_fraction", |f| f.wall_fraction),
    ("heading_turns", |f| f.heading_turns),
    ("turn_density", |f| f.turn_density),
    ("spread_area", |f| f.spread_area),
    ("coverage", |f| f.coverage),
];

#[test]
fn each_generator_gets_its_strategy_back() {
    let mut report = String::new();
    let mut failures = Vec::new();
    let mut missed = Vec::new();
    for (k, case) in CASES.iter().enumerate() {
        let expected = case.expected;
        let mut right = 0;
        let mut total = 0;
        let mut calls = std::collections::BTreeMap::<&str, usize>::new();
        let mut seen: Vec<Vec<f64>> = vec![Vec::new(); SUMMARY.len()];
        for (level, &noise) in NOISE_LEVELS.iter().enumerate() {
            for seed in 0..SEEDS {
                let seed = 1000 * k as u64 + 100 * level as u64 + seed;
                let (scene, track) = generate(case, seed, noise);
                let label = classify_track(&scene.pool(), &track).unwrap();
                total += 1;
                for (values, (_, get)) in seen.iter_mut().zip(SUMMARY) {
                    values.push(get(&label.features));
                }
                *calls.entry(label.strategy.name()).or_default() += 1;
                if label.strategy == expected {
                    right += 1;
                } else {
                    missed.push(format!(
                        "{} seed {seed} noise {noise}: called {} ({:?})",
                        case.name, label.strategy, label.features
                    ));
                }
                if label.spatial != expected.is_spatial() {
                    failures.push(format!(
                        "{} seed {seed} noise {noise}: called {} ({:?})",
                        case.name, label.strategy, label.features
                    ));
                }
                assert_eq!(label.spatial, label.strategy.is_spatial());
                assert_eq!(label.paper_class, label.strategy.paper_class());
                assert!((0.5..=1.0).contains(&label.confidence) || label.confidence == 0.0);
            }
        }
        let accuracy = right as f64 / total as f64;
        report.push_str(&format!(
            "{:<12} {:<17} {right:>2}/{total} = {:>5.1} %  {calls:?}\n",
            case.name,
            expected.name(),
            100.0 * accuracy
        ));
        for (values, (name, _)) in seen.iter_mut().zip(SUMMARY) {
            values.sort_by(f64::total_cmp);
            let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
            report.push_str(&format!(
                "    {name:<20} {:>8.3} {:>8.3} {:>8.3}\n",
                at(0.0),
                at(0.5),
                at(1.0)
            ));
        }
        if accuracy < 0.9 {
            failures.push(format!("{}: accuracy {accuracy}", case.name));
        }
    }
    println!("{report}");
    assert!(
        failures.is_empty(),
        "{report}\n{}\n\nmissed:\n{}",
        failures.join("\n"),
        missed.join("\n")
    );
}

/// The poses of `track` and the pool moved by `f`, which must be a similarity (radius scaled by
/// `scale`).
fn transformed(
    scene: &Scene,
    track: &[[f64; 2]],
    f: impl Fn([f64; 2]) -> [f64; 2],
    scale: f64,
) -> (Pool, Vec<[f64; 2]>) {
    let pool = scene.pool();
    let moved = Pool::new(
        f(pool.center()),
        scale * pool.radius(),
        f(pool.platform()),
        scale * pool.platform_radius(),
    )
    .unwrap();
    (moved, track.iter().map(|&p| f(p)).collect())
}

#[test]
fn calls_survive_translation_scaling_and_mirroring() {
    for (k, case) in CASES.iter().enumerate() {
        for seed in 0..4 {
            let (scene, track) = generate(case, 50_000 + 10 * k as u64 + seed, 0.5);
            let base = classify_track(&scene.pool(), &track).unwrap();
            let variants = [
                (
                    "translated",
                    transformed(&scene, &track, |p| [p[0] + 1234.5, p[1] - 987.25], 1.0),
                ),
                (
                    "scaled",
                    transformed(&scene, &track, |p| [2.0 * p[0], 2.0 * p[1]], 2.0),
                ),
                (
                    "mirrored",
                    transformed(&scene, &track, |p| [-p[0], p[1]], 1.0),
                ),
                (
                    "transposed",
                    transformed(&scene, &track, |p| [p[1], p[0]], 1.0),
                ),
            ];
            for (how, (pool, moved)) in variants {
                let label = classify_track(&pool, &moved).unwrap();
                assert_eq!(
                    label.strategy, base.strategy,
                    "{how}, {}, seed {seed}",
                    case.name
                );
                let (a, b) = (&label.features, &base.features);
                assert!((a.path_length - b.path_length).abs() < 1e-9);
                assert!((a.angular_sweep - b.angular_sweep).abs() < 1e-9);
                assert!((a.mean_heading_error - b.mean_heading_error).abs() < 1e-6);
                assert!((label.confidence - base.confidence).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn calls_do_not_depend_on_the_frame_rate() {
    for (k, case) in CASES.iter().enumerate() {
        for seed in 0..4 {
            let (scene, track) = generate(case, 60_000 + 10 * k as u64 + seed, 0.5);
            let base = classify_track(&scene.pool(), &track).unwrap();
            // The same swim sampled three times as often (two interpolated poses per step).
            let mut fine = vec![track[0]];
            for w in track.windows(2) {
                for f in [1.0 / 3.0, 2.0 / 3.0, 1.0] {
                    fine.push([
                        w[0][0] + f * (w[1][0] - w[0][0]),
                        w[0][1] + f * (w[1][1] - w[0][1]),
                    ]);
                }
            }
            let label = classify_track(&scene.pool(), &fine).unwrap();
            assert_eq!(label.strategy, base.strategy, "{}, seed {seed}", case.name);
        }
    }
}

#[test]
fn mapping_to_the_paper_and_to_spatial_is_the_documented_table() {
    let table = [
        ("thigmotaxis", false, "circling"),
        ("circling", false, "circling"),
        ("random_path", false, "circling"),
        ("scanning", false, "circling"),
        ("chaining", false, "circling"),
        ("directed_search", true, "uncertain_direct"),
        ("corrected_search", true, "uncertain_direct"),
        ("focal_search", true, "uncertain_direct"),
        ("direct_path", true, "direct"),
        ("immobile", false, "stuck"),
        ("unknown", false, "unknown"),
    ];
    let got: Vec<_> = AnimalStrategy::ALL
        .iter()
        .map(|s| (s.name(), s.is_spatial(), s.paper_class()))
        .collect();
    assert_eq!(got, table);
    assert!(AnimalStrategy::ALL
        .iter()
        .all(|s| s.paper_class() != "corner_test"));
}

#[test]
fn a_table_is_grouped_by_episode_in_any_row_order() {
    let mut episodes = Vec::new();
    let mut t = Vec::new();
    let mut x = Vec::new();
    let mut y = Vec::new();
    let (scene, a) = generate(&CASES[0], 7, 0.5);
    let mut rng = Rng::new(8);
    let b = scene.world(&thigmotaxis(&mut rng, &scene, 0.5), 0.005, &mut rng);
    // Episode 9 then 2, rows interleaved and each episode's rows reversed.
    let rows = a.len().max(b.len());
    for k in (0..rows).rev() {
        for (e, track) in [(9i64, &a), (2i64, &b)] {
            if let Some(p) = track.get(k) {
                episodes.push(e);
                t.push(k as i64);
                x.push(p[0]);
                y.push(p[1]);
            }
        }
    }
    let pool = scene.pool();
    let labels = classify_tracks(&pool, &episodes, &t, &x, &y).unwrap();
    assert_eq!(labels.len(), 2);
    assert_eq!(labels[0].0, 2);
    assert_eq!(labels[1].0, 9);
    assert_eq!(labels[0].1, classify_track(&pool, &b).unwrap());
    assert_eq!(labels[1].1, classify_track(&pool, &a).unwrap());
    assert_eq!(labels[1].1.strategy, AnimalStrategy::DirectPath);
    assert_eq!(labels[0].1.strategy, AnimalStrategy::Thigmotaxis);
}

fn unit_pool() -> Pool {
    Pool::new([0.0, 0.0], 1.0, [0.5, 0.0], 0.07).unwrap()
}

fn table_error(episodes: &[i64], t: &[i64], x: &[f64], y: &[f64]) -> String {
    classify_tracks(&unit_pool(), episodes, t, x, y)
        .unwrap_err()
        .to_string()
}

#[test]
fn malformed_tables_name_the_episode() {
    let ok_x = [0.0, 0.1, 0.2];
    let ok_y = [0.0, 0.0, 0.0];
    // Episode 3 is fine; episode 7 starts at t = 1.
    let msg = table_error(
        &[3, 3, 7, 7],
        &[0, 1, 1, 2],
        &[0.0, 0.1, 0.0, 0.1],
        &[0.0; 4],
    );
    assert!(msg.contains("episode 7") && msg.contains("t = 0"), "{msg}");
    let msg = table_error(&[5, 5, 5], &[-1, 0, 1], &ok_x, &ok_y);
    assert!(msg.contains("episode 5") && msg.contains("-1"), "{msg}");
    let msg = table_error(&[4, 4, 4], &[0, 2, 2], &ok_x, &ok_y);
    assert!(msg.contains("episode 4") && msg.contains("t = 2"), "{msg}");
    let msg = table_error(&[6, 6, 6], &[0, 1, 2], &[0.0, f64::NAN, 0.2], &ok_y);
    assert!(
        msg.contains("episode 6") && msg.contains("t = 1") && msg.contains("NaN"),
        "{msg}"
    );
    let msg = table_error(&[6, 6, 6], &[0, 1, 2], &ok_x, &[0.0, 0.0, f64::INFINITY]);
    assert!(msg.contains("episode 6") && msg.contains("t = 2"), "{msg}");
    let msg = table_error(&[8], &[0], &[0.0], &[0.0]);
    assert!(
        msg.contains("episode 8") && msg.contains("at least 2"),
        "{msg}"
    );
    let msg = table_error(&[1, 1], &[0, 1], &[0.0], &[0.0, 0.0]);
    assert!(msg.contains("differ in length"), "{msg}");
    assert!(classify_tracks(&unit_pool(), &[], &[], &[], &[])
        .unwrap()
        .is_empty());
}

#[test]
fn malformed_tracks_are_refused() {
    assert_eq!(
        classify_track(&unit_pool(), &[[0.0, 0.0]]),
        Err(TrackError::TooShort { poses: 1 })
    );
    let err = classify_track(&unit_pool(), &[[0.0, 0.0], [f64::NAN, 0.0]]).unwrap_err();
    assert!(err.to_string().contains("pose 1"), "{err}");
}

#[test]
fn invalid_pools_are_refused() {
    let outside = Pool::new([10.0, 10.0], 50.0, [55.0, 10.0], 6.0).unwrap_err();
    assert!(matches!(outside, PoolError::PlatformOutside { .. }));
    assert!(
        outside.to_string().contains("does not lie inside the pool"),
        "{outside}"
    );
    assert!(Pool::new([10.0, 10.0], 50.0, [54.0, 10.0], 6.0).is_ok());
    assert_eq!(
        Pool::new([0.0, 0.0], 0.0, [0.0, 0.0], 1.0),
        Err(PoolError::Radius(0.0))
    );
    assert_eq!(
        Pool::new([0.0, 0.0], 10.0, [0.0, 0.0], -1.0),
        Err(PoolError::PlatformRadius(-1.0))
    );
    assert!(matches!(
        Pool::new([f64::NAN, 0.0], 10.0, [0.0, 0.0], 1.0),
        Err(PoolError::NonFinite { .. })
    ));
}

#[test]
fn gaps_are_dropped_or_filled_on_the_line_and_counted() {
    use mwm_pipe::analysis::trajectory::{read_tracks, Missing, Repairs};
    use mwm_pipe::table::{Column, Table};
    // Episode 7: x = 10 t, y = 0, with t = 2 lost and t = 5 not finite; episode 8: its start lost.
    // Rows out of order.
    let t = Table::new("tracks")
        .with("episode", Column::I64(vec![7, 7, 7, 7, 7, 7, 8, 8, 8]))
        .with("t", Column::I64(vec![3, 0, 1, 2, 4, 5, 0, 1, 2]))
        .with(
            "x",
            Column::OptF64(vec![
                Some(30.0),
                Some(0.0),
                Some(10.0),
                None,
                Some(40.0),
                Some(f64::NAN),
                None,
                Some(1.0),
                Some(2.0),
            ]),
        )
        .with("y", Column::F64(vec![0.0; 9]));
    let (tracks, r) = read_tracks(&t, "f", Missing::Drop, None).unwrap();
    assert_eq!(tracks[0].x, vec![0.0, 10.0, 30.0, 40.0]);
    assert_eq!(tracks[1].x, vec![1.0, 2.0]);
    assert_eq!(tracks[0].time, None);
    assert_eq!(
        r,
        Repairs {
            dropped: 3,
            interpolated: 0,
            untimed: 0,
            outside: 0,
            tracks: 2
        }
    );
    let (tracks, r) = read_tracks(&t, "f", Missing::Interpolate, None).unwrap();
    // t = 2 lies between 10 and 30; t = 5 and episode 8's start have no sample after / before.
    assert_eq!(tracks[0].x, vec![0.0, 10.0, 20.0, 30.0, 40.0]);
    assert_eq!((r.dropped, r.interpolated, r.tracks), (2, 1, 2));
    let e = read_tracks(&t, "f", Missing::Error, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`x` is null in episode 7 at t = 2"), "{e}");
    // With times, interpolation is linear in time, and a repeated time is left out.
    let timed = t.clone().with(
        "time",
        Column::F64(vec![0.3, 0.0, 0.1, 0.25, 0.4, 0.5, 0.0, 0.1, 0.1]),
    );
    let (tracks, r) = read_tracks(&timed, "f", Missing::Interpolate, None).unwrap();
    assert!((tracks[0].x[2] - 25.0).abs() < 1e-12, "{:?}", tracks[0].x);
    assert_eq!(
        tracks[0].time.as_deref(),
        Some(&[0.0, 0.1, 0.25, 0.3, 0.4][..])
    );
    assert_eq!(
        tracks[1].x,
        vec![1.0],
        "the repeated time 0.1 at t = 2 is left out"
    );
    assert_eq!(r.untimed, 1);
}

#[test]
fn with_times_stillness_is_a_speed_so_the_sampling_rate_does_not_matter() {
    use mwm_pipe::analysis::animal::{classify_timed_track, STILL_SPEED};
    let pool = unit_pool();
    // Drifting at 0.03 R/s (still by speed) for 4 s, then swimming at 0.5 R/s for 1 s.
    let at = |s: f64| {
        if s <= 4.0 {
            [-0.6 + 0.03 * s, 0.3]
        } else {
            [-0.48 + 0.5 * (s - 4.0), 0.3]
        }
    };
    const { assert!(0.03 < STILL_SPEED && 0.5 > STILL_SPEED) };
    let mut fractions = Vec::new();
    for hz in [25.0, 10.0, 60.0] {
        let times: Vec<f64> = (0..=(5.0 * hz) as usize).map(|k| k as f64 / hz).collect();
        let track: Vec<[f64; 2]> = times.iter().map(|&s| at(s)).collect();
        let timed = classify_timed_track(&pool, &track, Some(&times)).unwrap();
        fractions.push(timed.features.stationary_fraction);
        if hz == 25.0 {
            // At 25 Hz the speed threshold and the per-sample one agree.
            let plain = classify_track(&pool, &track).unwrap();
            assert_eq!(
                plain.features.stationary_fraction,
                timed.features.stationary_fraction
            );
        }
    }
    for f in &fractions {
        assert!((f - 0.8).abs() < 0.02, "{fractions:?}");
    }
    // Times that do not rise are refused.
    let e = classify_timed_track(&pool, &[[0.0, 0.0], [0.1, 0.0]], Some(&[0.0, 0.0])).unwrap_err();
    assert!(e.to_string().contains("times must rise"), "{e}");
}

#[test]
fn positions_beyond_twice_the_radius_are_tracking_gaps() {
    use mwm_pipe::analysis::trajectory::{read_tracks, Missing, Reach};
    use mwm_pipe::table::{Column, Table};
    // A pool of radius 50 at (100, 100): reach 100. t = 2 is a glitch 1e6 away; t = 3 lies 100
    // from the centre, on the reach's edge, and is kept.
    let t = Table::new("tracks")
        .with("episode", Column::I64(vec![1; 5]))
        .with("t", Column::I64(vec![0, 1, 2, 3, 4]))
        .with("x", Column::F64(vec![100.0, 110.0, 1e6, 200.0, 130.0]))
        .with("y", Column::F64(vec![100.0; 5]));
    let reach = Reach {
        centre: [100.0, 100.0],
        max: 100.0,
    };
    let (tracks, r) = read_tracks(&t, "f", Missing::Drop, Some(reach)).unwrap();
    assert_eq!(tracks[0].x, vec![100.0, 110.0, 200.0, 130.0]);
    assert_eq!((r.dropped, r.outside, r.tracks), (1, 1, 1));
    let (tracks, r) = read_tracks(&t, "f", Missing::Interpolate, Some(reach)).unwrap();
    // Halfway between 110 (t = 1) and 200 (t = 3).
    assert_eq!(tracks[0].x, vec![100.0, 110.0, 155.0, 200.0, 130.0]);
    assert_eq!((r.interpolated, r.outside), (1, 1));
    let e = read_tracks(&t, "f", Missing::Error, Some(reach))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("episode 1 at t = 2 lies 9.999e5 from the pool centre, beyond 100"),
        "{e}"
    );
    // Without a reach the position is taken as it is.
    let (tracks, _) = read_tracks(&t, "f", Missing::Drop, None).unwrap();
    assert_eq!(tracks[0].x[2], 1e6);
}

// ---- Hand labels in a lab's own words: reading them, fitting on them, scoring leave-animals-out.

use mwm_pipe::analysis::animal_model::{
    leave_animals_out, parse_track_labels, score, LabelsSpec, Learner, Row, RuleList, TrackLabel,
    Vocabulary,
};
use mwm_pipe::analysis::forest::ForestParams;
use mwm_pipe::table::{Column, Table};

/// One pool for a whole labelled set (a lab's file has one pool): radius 100 at the origin, the
/// platform of radius 6 at 0.5 R.
fn lab_scene() -> Scene {
    Scene {
        center: [0.0, 0.0],
        radius: 100.0,
        goal: [-0.5, 0.1],
        rho: 0.06,
    }
}

/// A labelled set in a made-up vocabulary: 6 animals, each with 5 tracks of each of four
/// generators (`straight` = direct, `near` = focal search, `wall` = thigmotaxis, `middle` =
/// scanning), noise varying; each animal's first wall track is tagged `wall middle` (one-sided, two
/// tags) and its first straight track `straight wall` (mixed sides). Returns the tracks (episode,
/// poses, animal, tags).
fn lab_set() -> Vec<(i64, Vec<[f64; 2]>, String, &'static str)> {
    let scene = lab_scene();
    let kinds: [(&str, Generator); 4] = [
        ("straight", direct),
        ("near", focal),
        ("wall", thigmotaxis),
        ("middle", scanning),
    ];
    let mut out = Vec::new();
    for animal in 0..6u64 {
        for (k, (tag, generator)) in kinds.iter().enumerate() {
            for rep in 0..5u64 {
                let episode = out.len() as i64;
                let mut rng = Rng::new(90_000 + 1000 * animal + 100 * k as u64 + rep);
                let noise = rep as f64 / 4.0;
                let q = generator(&mut rng, &scene, noise);
                let track = scene.world(&q, jitter(noise), &mut rng);
                let tags = match (*tag, episode % 10) {
                    ("wall", 0) => "wall middle",
                    ("straight", 0) => "straight wall",
                    (t, _) => t,
                };
                out.push((episode, track, format!("rat{animal}"), tags));
            }
        }
    }
    out
}

fn lab_labels_csv(set: &[(i64, Vec<[f64; 2]>, String, &str)]) -> String {
    let mut csv = "episode,day,rat,labels\n".to_string();
    for (e, _, animal, tags) in set {
        csv.push_str(&format!("{e},1,{animal},{tags}\n"));
    }
    csv
}

fn spec(spatial: &[&str]) -> LabelsSpec {
    LabelsSpec {
        spatial: Some(spatial.iter().map(|s| s.to_string()).collect()),
        ..LabelsSpec::default()
    }
}

#[test]
fn labels_in_a_shipped_or_an_own_vocabulary_are_read_with_their_sides() {
    let text = "# a comment\nepisode,rat id,labels\n1,a,TT IC\n2,a,df\n3,b,\"Scanning_Target SO\"\n4,b,\n5,c,TT TT ST\n";
    let gehring = LabelsSpec {
        vocabulary: Some(Vocabulary::gehring()),
        animal_column: Some("rat id".into()),
        ..LabelsSpec::default()
    };
    let l = parse_track_labels(text, "g.csv", &gehring).unwrap();
    let code = |k: usize| l.vocabulary.classes[k].code.as_str();
    // Episode 4 has no tag: not labelled, skipped. Repeated tags count once.
    assert_eq!(
        l.rows.iter().map(|r| r.episode).collect::<Vec<_>>(),
        [1, 2, 3, 5]
    );
    let tags: Vec<Vec<&str>> = l
        .rows
        .iter()
        .map(|r| r.tags.iter().map(|&k| code(k)).collect())
        .collect();
    assert_eq!(
        tags,
        [
            vec!["TT", "IC"],
            vec!["DF"],
            vec!["ST", "SO"],
            vec!["TT", "ST"]
        ]
    );
    let sides: Vec<Option<bool>> = l.rows.iter().map(|r| r.side(&l.vocabulary)).collect();
    assert_eq!(sides, [Some(false), Some(true), Some(true), None]);
    assert_eq!(l.rows[1].single().map(code), Some("DF"));
    assert_eq!(l.rows[0].single(), None);
    assert_eq!(l.rows[2].animal.as_deref(), Some("b"));
    assert_eq!(l.rows[2].line, 5);
    // SO counted non-spatial by the user's own mapping.
    let l = parse_track_labels(
        text,
        "g.csv",
        &LabelsSpec {
            spatial: Some(vec!["ST".into(), "DF".into()]),
            ..gehring.clone()
        },
    )
    .unwrap();
    assert_eq!(l.rows[2].side(&l.vocabulary), None);
    // In the file's own words: classes in order of appearance, no sides without a mapping.
    let own = "episode,animal,label\n7,m1,swim\n8,m2,float wall\n";
    let l = parse_track_labels(own, "own.csv", &LabelsSpec::default()).unwrap();
    assert_eq!(l.vocabulary.codes(), ["swim", "float", "wall"]);
    assert!(!l.vocabulary.has_mapping());
    assert_eq!(l.rows[0].side(&l.vocabulary), None);
    let l = parse_track_labels(own, "own.csv", &spec(&["swim"])).unwrap();
    assert_eq!(
        l.rows
            .iter()
            .map(|r| r.side(&l.vocabulary))
            .collect::<Vec<_>>(),
        [Some(true), Some(false)]
    );
}

#[test]
fn bad_labels_files_name_file_line_and_column() {
    let gehring = LabelsSpec {
        vocabulary: Some(Vocabulary::gehring()),
        ..LabelsSpec::default()
    };
    let err = |text: &str, spec: &LabelsSpec| {
        parse_track_labels(text, "lab.csv", spec)
            .unwrap_err()
            .to_string()
    };
    let m = err("episode,rat,labels\n1,a,TT\n2,a,TT XX\n", &gehring);
    assert!(
        m.contains("lab.csv: line 3, column `labels`")
            && m.contains("`XX`")
            && m.contains("TT, IC, SC, ST, SO, DF"),
        "{m}"
    );
    let m = err("episode,rat,labels\n1,a,TT\n1,b,IC\n", &gehring);
    assert!(
        m.contains("line 3, column `episode`") && m.contains("first on line 2"),
        "{m}"
    );
    let m = err("episode,rat,labels\n1.5,a,TT\n", &gehring);
    assert!(
        m.contains("line 2, column `episode`") && m.contains("`1.5`"),
        "{m}"
    );
    let m = err("episode,rat,labels\n1,a\n", &gehring);
    assert!(
        m.contains("line 2") && m.contains("2 fields, the header has 3"),
        "{m}"
    );
    let m = err("episode,rat,labels\n1,,TT\n", &gehring);
    assert!(m.contains("line 2, column `rat`"), "{m}");
    let m = err("track,labels\n1,TT\n", &gehring);
    assert!(
        m.contains("lab.csv") && m.contains("no `episode` column"),
        "{m}"
    );
    let m = err("episode,what\n1,TT\n", &gehring);
    assert!(m.contains("no tag column"), "{m}");
    let m = err("episode,labels\n1,swim\n", &spec(&["fly"]));
    assert!(
        m.contains("`fly` is not a class") && m.contains("swim"),
        "{m}"
    );
    let m = err("", &gehring);
    assert!(m.contains("lab.csv: empty"), "{m}");
}

/// Cohen's κ from a matrix's counts, written out independently of the library.
fn kappa_by_hand(counts: &[Vec<usize>]) -> f64 {
    let n: usize = counts.iter().flatten().sum();
    let n = n as f64;
    let k = counts.len();
    let po = (0..k).map(|i| counts[i][i]).sum::<usize>() as f64 / n;
    let pe = (0..k)
        .map(|i| {
            let row: usize = counts[i].iter().sum();
            let col: usize = counts.iter().map(|r| r[i]).sum();
            row as f64 * col as f64
        })
        .sum::<f64>()
        / (n * n);
    (po - pe) / (1.0 - pe)
}

#[test]
fn scores_count_single_tag_tracks_and_one_sided_tracks_with_hand_computed_kappa() {
    let v = Vocabulary::gehring();
    let (tt, ic, df, so) = (0, 1, 5, 4);
    let label = |tags: Vec<usize>| TrackLabel {
        line: 0,
        episode: 0,
        tags,
        animal: None,
    };
    let labels = [
        label(vec![tt]),
        label(vec![tt]),
        label(vec![df]),
        label(vec![df]),
        label(vec![so]),
        label(vec![tt, ic]),
        label(vec![tt, df]),
    ];
    let calls = [
        Some(tt),
        Some(df),
        Some(df),
        Some(so),
        None,
        Some(ic),
        Some(tt),
    ];
    let s = score(&labels, &calls, &v);
    // Strategy: the 5 single-tag tracks; right: TT→TT and DF→DF.
    assert_eq!(s.strategy.total(), 5);
    assert!((s.strategy.accuracy() - 0.4).abs() < 1e-12);
    assert_eq!(s.strategy.counts[df][so], 1);
    assert_eq!(s.strategy.counts[so][6], 1, "none is the last column");
    // Rows TT 2, DF 2, SO 1; columns TT 1, DF 2, SO 1, none 1: p_o = 2/5, p_e = (2·1 + 2·2 + 1·1)/25
    // = 7/25, κ = (10/25 − 7/25) / (18/25) = 1/6.
    assert!((s.strategy.kappa() - 1.0 / 6.0).abs() < 1e-12);
    // Spatial: the 6 one-sided tracks (not TT DF): non-spatial TT, TT, TT IC called
    // non, spatial, non; spatial DF, DF, SO called spatial, spatial, none.
    let m = s.spatial.unwrap();
    assert_eq!(m.counts, vec![vec![2, 0, 1], vec![1, 2, 0], vec![0, 0, 0]]);
    assert!((m.accuracy() - 4.0 / 6.0).abs() < 1e-12);
    assert!((m.kappa() - kappa_by_hand(&m.counts)).abs() < 1e-12);
    // Rows 3, 3; columns 3, 2, 1: p_e = (9 + 6)/36, κ = (24/36 − 15/36)/(21/36) = 3/7.
    assert!((m.kappa() - 3.0 / 7.0).abs() < 1e-12);
}

fn lab_rows(set: &[(i64, Vec<[f64; 2]>, String, &str)]) -> Vec<Row> {
    let pool = lab_scene().pool();
    set.iter()
        .map(|(_, track, _, _)| classify_track(&pool, track).unwrap().features.values())
        .collect()
}

#[test]
fn a_forest_fitted_on_other_animals_calls_a_new_animals_tracks_in_the_labs_words() {
    let set = lab_set();
    let labels = parse_track_labels(
        &lab_labels_csv(&set),
        "lab.csv",
        &spec(&["straight", "near"]),
    )
    .unwrap();
    assert_eq!(labels.animal_column.as_deref(), Some("rat"));
    let rows = lab_rows(&set);
    let params = ForestParams {
        trees: 50,
        ..ForestParams::default()
    };
    let calls = leave_animals_out(
        &rows,
        &labels.rows,
        &labels.vocabulary,
        Learner::Forest,
        &params,
        2,
    )
    .unwrap();
    assert!(calls.rules.is_empty(), "the forest tunes no rules");
    let calls = calls.calls;
    let s = score(&labels.rows, &calls, &labels.vocabulary);
    // 120 tracks: 6 straight and 6 wall tracks carry two tags.
    assert_eq!(s.strategy.total(), 108);
    let m = s.spatial.as_ref().unwrap();
    assert_eq!(m.total(), 114, "the 6 `straight wall` tracks mix the sides");
    assert!(s.strategy.accuracy() >= 0.9, "{}", s.strategy.render());
    assert!(m.accuracy() >= 0.95, "{}", m.render());
    assert!((s.strategy.kappa() - kappa_by_hand(&s.strategy.counts)).abs() < 1e-12);
    // The same folds on one thread give the same calls.
    let again = leave_animals_out(
        &rows,
        &labels.rows,
        &labels.vocabulary,
        Learner::Forest,
        &params,
        1,
    )
    .unwrap();
    assert_eq!(calls, again.calls);
    // One animal cannot be held out against the others.
    let one: Vec<TrackLabel> = labels
        .rows
        .iter()
        .map(|l| TrackLabel {
            animal: Some("solo".into()),
            ..l.clone()
        })
        .collect();
    let e = leave_animals_out(&rows, &one, &labels.vocabulary, Learner::Forest, &params, 1)
        .unwrap_err();
    assert!(e.to_string().contains("at least 2 animals"), "{e}");
}

#[test]
fn tuning_the_gehring_rules_on_labelled_tracks_does_not_lose_accuracy() {
    // The lab's four kinds in Gehring's words: direct finding, scanning target, thigmotaxis,
    // scanning.
    let set: Vec<_> = lab_set()
        .into_iter()
        .map(|(e, t, a, tags)| {
            let g = match tags.split(' ').next() {
                Some("straight") => "DF",
                Some("near") => "ST",
                Some("wall") => "TT",
                _ => "SC",
            };
            (e, t, a, g)
        })
        .collect();
    let labels = parse_track_labels(
        &lab_labels_csv(&set),
        "lab.csv",
        &LabelsSpec {
            vocabulary: Some(Vocabulary::gehring()),
            ..LabelsSpec::default()
        },
    )
    .unwrap();
    let v = &labels.vocabulary;
    let rows = lab_rows(&set);
    let accuracy = |rules: &RuleList| {
        let calls: Vec<Option<usize>> = rows.iter().map(|r| rules.classify(r, v)).collect();
        score(&labels.rows, &calls, v).strategy.accuracy()
    };
    let start = RuleList::gehring_start();
    let tuned = start.tune(&rows, &labels.rows, v);
    assert!(
        accuracy(&tuned) >= accuracy(&start),
        "{} < {}",
        accuracy(&tuned),
        accuracy(&start)
    );
    assert!(accuracy(&tuned) >= 0.9, "{}", accuracy(&tuned));
    // Leave-animals-out tuning calls every track, and gives one tuned list per animal held out,
    // the same on one thread as on two.
    let folds = |threads| {
        leave_animals_out(
            &rows,
            &labels.rows,
            v,
            Learner::GehringRules,
            &ForestParams::default(),
            threads,
        )
        .unwrap()
    };
    let cv = folds(2);
    assert!(cv.calls.iter().all(Option::is_some));
    assert!(score(&labels.rows, &cv.calls, v).strategy.accuracy() >= 0.85);
    let animals: std::collections::BTreeSet<_> =
        labels.rows.iter().map(|l| l.animal.clone()).collect();
    assert_eq!(cv.rules.len(), animals.len());
    assert_eq!(cv, folds(1));
    // The thresholds the folds choose: each the median of the folds' own.
    let chosen = RuleList::median(&cv.rules).unwrap();
    for (r, (code, conditions)) in chosen.rules.iter().enumerate() {
        for (c, condition) in conditions.iter().enumerate() {
            let mut t: Vec<f64> = cv.rules.iter().map(|l| l.rules[r].1[c].threshold).collect();
            t.sort_by(f64::total_cmp);
            let (below, above) = (
                t.iter().filter(|&&x| x < condition.threshold).count(),
                t.iter().filter(|&&x| x > condition.threshold).count(),
            );
            assert!(
                below <= t.len() / 2 && above <= t.len() / 2,
                "{code} {}: {} is no median of {t:?}",
                condition.feature,
                condition.threshold
            );
        }
    }
    assert!(accuracy(&chosen) >= 0.85, "{}", accuracy(&chosen));
}

#[test]
fn the_median_of_rule_lists_is_taken_threshold_by_threshold() {
    let shifted = |d: f64| {
        let mut l = RuleList::gehring_start();
        for (_, conditions) in &mut l.rules {
            for c in conditions {
                c.threshold += d;
            }
        }
        l
    };
    // Odd count: the middle list; even count: halfway between the middle two.
    assert_eq!(
        RuleList::median(&[shifted(0.3), shifted(-0.1), shifted(0.1)]),
        Some(shifted(0.1))
    );
    let even = RuleList::median(&[shifted(0.0), shifted(0.2)]).unwrap();
    let df_efficiency = even.rules[0].1[1];
    assert_eq!(df_efficiency.feature, "path_efficiency");
    assert!((df_efficiency.threshold - 0.8).abs() < 1e-12);
    assert_eq!(RuleList::median(&[]), None);
    // Lists of different rules have no threshold-by-threshold median.
    let mut other = RuleList::gehring_start();
    other.rules.pop();
    assert_eq!(RuleList::median(&[RuleList::gehring_start(), other]), None);
}

fn lab_files(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let set = lab_set();
    let (mut e, mut t, mut x, mut y) = (vec![], vec![], vec![], vec![]);
    for (episode, track, _, _) in &set {
        for (k, p) in track.iter().enumerate() {
            e.push(*episode);
            t.push(k as i64);
            x.push(p[0]);
            y.push(p[1]);
        }
    }
    let tracks = dir.join("tracks.parquet");
    Table::new("tracks")
        .with("episode", Column::I64(e))
        .with("t", Column::I64(t))
        .with("x", Column::F64(x))
        .with("y", Column::F64(y))
        .write_parquet(&tracks)
        .unwrap();
    let labels = dir.join("labels.csv");
    std::fs::write(&labels, lab_labels_csv(&set)).unwrap();
    (tracks, labels)
}

fn mwm(args: &[&str]) -> std::process::Output {
    bin().args(args).output().unwrap()
}

const LAB_POOL: [&str; 8] = [
    "--arena",
    "circle",
    "--center",
    "0,0",
    "--radius",
    "100",
    "--platform",
    "-50,10,6",
];

#[test]
fn tool_classify_fits_on_a_labs_labels_and_writes_features() {
    let dir = tempfile::tempdir().unwrap();
    let (tracks, labels) = lab_files(dir.path());
    let (out, feats) = (
        dir.path().join("calls.parquet"),
        dir.path().join("f.parquet"),
    );
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let (tracks_s, labels_s, out_s, feats_s) = (s(&tracks), s(&labels), s(&out), s(&feats));
    let mut args = vec![
        "tool",
        "classify",
        "--trajectories",
        &tracks_s,
        "--labels",
        &labels_s,
    ];
    args.extend(LAB_POOL);
    args.extend([
        "--spatial",
        "straight,near",
        "--out",
        &out_s,
        "--features",
        &feats_s,
    ]);
    let o = mwm(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = Table::read_parquet(&out).unwrap();
    let set = lab_set();
    let calls = r.strs("animal_strategy").unwrap();
    let spatial = r.bools("spatial").unwrap();
    // Fitted on these very tracks: each single-tag track gets its own tag back.
    let mut right = 0;
    for (k, (_, _, _, tags)) in set.iter().enumerate() {
        if !tags.contains(' ') {
            right += usize::from(calls[k] == *tags);
        }
        assert_eq!(spatial[k], calls[k] == "straight" || calls[k] == "near");
    }
    assert!(right >= 105, "{right} of 108");
    assert_eq!(r.meta("vocabulary"), Some("own"));
    assert!(r.column("class").is_err(), "own words have no paper class");
    // The features table: episode and the 22 features, as the library computes them.
    let f = Table::read_parquet(&feats).unwrap();
    let pool = lab_scene().pool();
    let expected = classify_track(&pool, &set[7].1).unwrap().features.values();
    for (k, name) in TrackFeatures::NAMES.iter().enumerate() {
        assert_eq!(f.f64s(name).unwrap()[7], expected[k], "{name}");
    }
    assert_eq!(f.i64s("episode").unwrap().len(), set.len());
    // Gehring's rules as shipped, without labels, in Gehring's words.
    let mut args = vec![
        "tool",
        "classify",
        "--trajectories",
        &tracks_s,
        "--vocabulary",
        "gehring",
        "--out",
        &out_s,
    ];
    args.extend(LAB_POOL);
    let o = mwm(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = Table::read_parquet(&out).unwrap();
    assert!(r
        .strs("animal_strategy")
        .unwrap()
        .iter()
        .all(|c| ["TT", "IC", "SC", "ST", "SO", "DF"].contains(&c.as_str())));
    assert_eq!(r.meta("vocabulary"), Some("gehring"));
    // A tag outside the named vocabulary: refused, naming file, line and column; nothing written.
    std::fs::remove_file(&out).unwrap();
    let mut args = vec![
        "tool",
        "classify",
        "--trajectories",
        &tracks_s,
        "--labels",
        &labels_s,
        "--vocabulary",
        "gehring",
        "--out",
        &out_s,
    ];
    args.extend(LAB_POOL);
    let o = mwm(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{labels_s}: line 2, column `labels`: `straight`")),
        "{err}"
    );
    assert!(!out.exists());
    // The forest needs labels.
    let mut args = vec![
        "tool",
        "classify",
        "--trajectories",
        &tracks_s,
        "--method",
        "forest",
    ];
    args.extend(LAB_POOL);
    let o = mwm(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs --labels"));
}

#[test]
fn tool_strategy_eval_in_gehrings_words_scores_the_forest_and_every_rule_list() {
    let dir = tempfile::tempdir().unwrap();
    let (tracks, _) = lab_files(dir.path());
    // The lab's four kinds in Gehring's words; the two-tag tracks keep a second tag.
    let set: Vec<_> = lab_set()
        .into_iter()
        .map(|(e, t, a, tags)| {
            let g = match tags {
                "straight wall" => "DF TT",
                t if t.starts_with("straight") => "DF",
                t if t.starts_with("near") => "ST",
                t if t.starts_with("wall") => "TT",
                _ => "SC",
            };
            (e, t, a, g)
        })
        .collect();
    let singles = set.iter().filter(|s| !s.3.contains(' ')).count();
    let labels = dir.path().join("gehring.csv");
    std::fs::write(&labels, lab_labels_csv(&set)).unwrap();
    let mut args = vec![
        "tool",
        "strategy-eval",
        "--trajectories",
        tracks.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--vocabulary",
        "gehring",
        "--json",
    ];
    args.extend(LAB_POOL);
    let o = mwm(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("the Gehring rules chosen by the 6 folds"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let methods: Vec<&str> = v["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(
        methods,
        [
            "forest",
            "gehring-rules",
            "gehring-rules-start",
            "gehring-rules-shipped",
            "garthe-rules"
        ]
    );
    for m in v["methods"].as_array().unwrap() {
        assert_eq!(m["strategy"]["tracks"], singles, "{}", m["method"]);
    }
}

#[test]
fn tool_strategy_eval_scores_a_labs_labels_leave_animals_out() {
    let dir = tempfile::tempdir().unwrap();
    let (tracks, labels) = lab_files(dir.path());
    let (tracks_s, labels_s) = (tracks.to_str().unwrap(), labels.to_str().unwrap());
    let mut args = vec![
        "tool",
        "strategy-eval",
        "--trajectories",
        tracks_s,
        "--labels",
        labels_s,
    ];
    args.extend(LAB_POOL);
    args.extend(["--spatial", "straight,near", "--json"]);
    let o = mwm(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["animals"], 6);
    assert_eq!(v["labelled_tracks"], 120);
    let methods = v["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 1, "own words: the forest only");
    let forest = &methods[0];
    assert_eq!(forest["method"], "forest");
    for level in ["strategy", "spatial"] {
        let m = &forest[level];
        let counts: Vec<Vec<usize>> = serde_json::from_value(m["confusion"].clone()).unwrap();
        let total: usize = counts.iter().flatten().sum();
        let diag: usize = (0..counts.len()).map(|k| counts[k][k]).sum();
        assert_eq!(m["tracks"], total);
        let acc = m["accuracy"].as_f64().unwrap();
        assert!((acc - diag as f64 / total as f64).abs() < 1e-12, "{level}");
        assert!((m["kappa"].as_f64().unwrap() - kappa_by_hand(&counts)).abs() < 1e-12);
        assert!(acc >= 0.9, "{level}: {acc}");
    }
    // Without an animal column, refused.
    let no_animal = dir.path().join("no_animal.csv");
    std::fs::write(&no_animal, "episode,labels\n0,straight\n1,wall\n").unwrap();
    let mut args = vec![
        "tool",
        "strategy-eval",
        "--trajectories",
        tracks_s,
        "--labels",
        no_animal.to_str().unwrap(),
    ];
    args.extend(LAB_POOL);
    let o = mwm(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no animal column"));
}

#[test]
fn the_gehring_rules_name_track_features_and_gehring_words() {
    let v = Vocabulary::gehring();
    for list in [RuleList::gehring_start(), RuleList::gehring()] {
        for (code, conditions) in &list.rules {
            assert!(v.index(code).is_some(), "{code}");
            for c in conditions {
                assert!(TrackFeatures::NAMES.contains(&c.feature), "{}", c.feature);
            }
        }
        assert!(v.index(list.otherwise).is_some());
    }
    assert!(RuleList::gehring()
        .to_string()
        .starts_with("DF if success ≥ 0.500, path_efficiency ≥ 0.448"));
    // The long names and any case name the same class; a wrong word names none.
    assert_eq!(v.index("direct finding"), v.index("df"));
    assert_eq!(v.index("Self-Orienting"), Some(4));
    assert_eq!(v.index("chaining"), None);
}

#[test]
fn kappa_of_a_hand_computed_two_by_two_matrix() {
    // 50 tracks [[20, 5], [10, 15]]: p_o = 0.7; rows 25, 25, columns 30, 20, so
    // p_e = (25·30 + 25·20) / 2500 = 0.5 and κ = (0.7 − 0.5) / 0.5 = 0.4.
    let mut m = mwm_pipe::analysis::animal_model::Matrix::new(vec!["a".into(), "b".into()]);
    for (t, p, n) in [(0, 0, 20), (0, 1, 5), (1, 0, 10), (1, 1, 15)] {
        for _ in 0..n {
            m.add(t, p);
        }
    }
    assert!((m.accuracy() - 0.7).abs() < 1e-12);
    assert!((m.kappa() - 0.4).abs() < 1e-12);
    assert_eq!(m.recall(1), (15, 25));
    assert!(m.render().contains("15/25 (60.0 %)"));
}
