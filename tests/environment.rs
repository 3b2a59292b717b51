//! Hand-computed geometry and rules of the environment (REFERENCE_SPEC §A.13 vectors and more).

use mwm_pipe::aux_tasks::AuxTask;
use mwm_pipe::envs::replay::reference_aux_vector;
use mwm_pipe::envs::BatchedEnv;
use mwm_pipe::maze::geometry::{MAX_GOAL_DIST, MAX_LEN};
use mwm_pipe::maze::{
    Action, EnvConfig, MazeEnv, Obstacle, Pose, Revision, RewardShaping, Side, Variant,
};
use std::f64::consts::PI;

fn env_at(variant: Variant, revision: Revision, x: f64, y: f64, theta: f64) -> MazeEnv {
    let mut config = EnvConfig::new(variant.layout());
    config.revision = revision;
    let mut env = MazeEnv::new(config, 0);
    env.start_episode(Pose { x, y, theta });
    env
}

fn colour_codes(env: &MazeEnv) -> Vec<u8> {
    env.observation()[..12]
        .iter()
        .map(|v| (v * 6.0).round() as u8)
        .collect()
}

fn distances_units(env: &MazeEnv) -> Vec<f64> {
    env.observation()[12..]
        .iter()
        .map(|v| v * MAX_LEN)
        .collect()
}

const BOTH: [Revision; 2] = [Revision::Training, Revision::PpoAux];

#[test]
fn vector_a_distances_and_walk() {
    let expected = [
        283.73398790,
        272.29688659,
        263.50406859,
        256.98917097,
        252.49881765,
        249.86709211,
        249.0,
        249.86709211,
        252.49881765,
        256.98917097,
        263.50406859,
        272.29688659,
    ];
    for rev in BOTH {
        let mut env = env_at(Variant::NorthPoster, rev, 50.0, 150.0, 0.0);
        assert_eq!(colour_codes(&env), vec![1; 12]);
        for (d, e) in distances_units(&env).iter().zip(expected) {
            assert!((d - e).abs() < 1e-7, "{rev:?}: {d} vs {e}");
        }
        let mut positions = vec![];
        for a in [1, 1, 0, 0, 2, 3, 1] {
            env.step(Action::from_index(a).unwrap());
            positions.push((env.pose().x, env.pose().y));
        }
        assert_eq!(positions[0], (60.0, 150.0));
        assert_eq!(positions[1], (70.0, 150.0));
        let p = env.pose();
        assert!((p.x - 79.800_665_778_412_42).abs() < 1e-9);
        assert!((p.y - 148.013_306_692_049_38).abs() < 1e-9);
        assert!((p.theta + 0.200_000_000_000_000_18).abs() < 1e-15);
        let final_distances = [
            0.5378829141452434,
            0.5991739529943427,
            0.5999854654556085,
            0.5737791639089626,
            0.5534467475883577,
            0.5381129317981747,
            0.5271660081197687,
            0.5201939808752141,
            0.5169449505805483,
            0.517304281180215,
            0.5212845655285828,
            0.529026716682208,
        ];
        for (d, e) in env.observation()[12..].iter().zip(final_distances) {
            assert!((d - e).abs() < 1e-9, "{rev:?}: {d} vs {e}");
        }
    }
}

#[test]
fn vector_b_wall_stop_one_unit_before() {
    let mut env = env_at(Variant::NorthPoster, Revision::Training, 20.0, 150.0, PI);
    let o = env.step(Action::Forward);
    assert!((env.pose().x - 10.0).abs() < 1e-12);
    assert_eq!((o.reward, o.done, o.collision), (0.0, false, None));
    let o = env.step(Action::Forward);
    assert!((env.pose().x - 2.0).abs() < 1e-12, "{}", env.pose().x);
    assert_eq!(o.collision, Some(Obstacle::Wall(Side::West)));
    assert_eq!(o.reward, 0.0);
    let before = env.pose();
    let o = env.step(Action::Forward);
    assert_eq!(env.pose(), before, "already 1 unit away: no move");
    assert_eq!(o.collision, Some(Obstacle::Wall(Side::West)));
    // The later revision's +1e-8 term leaves a 3e-11 deficit (spec: 1.9999999999700009).
    let mut c = env_at(Variant::NorthPoster, Revision::PpoAux, 20.0, 150.0, PI);
    c.step(Action::Forward);
    c.step(Action::Forward);
    assert!(
        (c.pose().x - 1.999_999_999_970_000_9).abs() < 1e-12,
        "{}",
        c.pose().x
    );
}

#[test]
fn vector_c_goal_reached() {
    for (rev, x) in [
        (Revision::Training, 239.0),
        (Revision::PpoAux, 238.999_999_999_5),
    ] {
        let mut env = env_at(Variant::NorthPoster, rev, 230.0, 70.0, 0.0);
        let o = env.step(Action::Forward);
        assert!((env.pose().x - x).abs() < 1e-9, "{rev:?} {}", env.pose().x);
        assert_eq!(
            (o.reward, o.done, o.collision),
            (1.0, true, Some(Obstacle::Goal))
        );
    }
}

#[test]
fn vectors_d_f_g_h_colours() {
    let d = env_at(
        Variant::FourWallColours,
        Revision::Training,
        150.0,
        150.0,
        PI / 2.0,
    );
    assert_eq!(colour_codes(&d), vec![2; 12]);
    let g = env_at(
        Variant::TwoAsymmetricWallColours,
        Revision::Training,
        150.0,
        150.0,
        PI,
    );
    assert_eq!(colour_codes(&g), vec![2; 12]);
    let poster = vec![1, 1, 1, 1, 4, 4, 4, 4, 4, 1, 1, 1];
    let h = env_at(Variant::EastPoster, Revision::Training, 150.0, 150.0, 0.0);
    assert_eq!(colour_codes(&h), poster);
    let f = env_at(
        Variant::NorthPoster,
        Revision::Training,
        150.0,
        150.0,
        PI / 2.0,
    );
    assert_eq!(colour_codes(&f), poster);
    let expected = [
        0.40018612862229525,
        0.38405493006524644,
        0.3716533005646259,
        0.3624645118795088,
        0.3537410532470296,
        0.35005410780592894,
        0.3488393453854965,
        0.35005410780592894,
        0.35374105324702954,
        0.3624645118795088,
        0.3716533005646259,
        0.3840549300652464,
    ];
    for (d, e) in f.observation()[12..].iter().zip(expected) {
        assert!((d - e).abs() < 1e-12, "{d} vs {e}");
    }
    assert!((f.observation()[18] - 148.0 / MAX_LEN).abs() < 1e-12);
}

#[test]
fn vector_e_aux_targets_after_turn_and_move() {
    let mut env = env_at(Variant::NorthPoster, Revision::Training, 100.0, 200.0, 2.5);
    env.step(Action::TurnRight);
    assert!((env.pose().theta - 2.3).abs() < 1e-15);
    let aux = reference_aux_vector(&env);
    let expected = [
        (2, 0.7321127382227188),
        (3, 0.2321127382227188),
        (6, 0.46785562825394),
        (7, 1.0),
        (8, 0.0),
        (9, 0.0),
        (12, 2.0),
    ];
    for (i, e) in expected {
        assert!((aux[i] - e).abs() < 1e-12, "aux[{i}] = {} vs {e}", aux[i]);
    }
    env.step(Action::Forward);
    let p = env.pose();
    assert!((p.x - 93.337_239_787_201_75).abs() < 1e-12);
    assert!((p.y - 207.457_052_121_767_2).abs() < 1e-12);
    assert!((reference_aux_vector(&env)[6] - 0.491_243_668_975_313_63).abs() < 1e-12);
    assert!((AuxTask::GoalDistance.target(&p).unwrap() - 0.491_243_668_975_313_63).abs() < 1e-12);
}

#[test]
fn ray_just_beside_a_corner_sees_the_wall_it_hits() {
    // Ray 6 points along the heading (offset 0 under the training revision).
    for (target, colour) in [((1.0, 1.5), 3u8), ((1.5, 1.0), 5u8)] {
        let theta = (target.1 - 150.0f64).atan2(target.0 - 150.0);
        let env = env_at(
            Variant::FourWallColours,
            Revision::Training,
            150.0,
            150.0,
            theta,
        );
        assert_eq!(
            colour_codes(&env)[6],
            colour,
            "West is blue (3), South is purple (5)"
        );
        let want = ((target.0 - 150.0f64).powi(2) + (target.1 - 150.0f64).powi(2)).sqrt();
        assert!((distances_units(&env)[6] - want).abs() < 1e-9);
    }
    // Exactly through the inner corner (1, 1): both walls are hit at the same distance.
    let theta = (-149.0f64).atan2(-149.0);
    let env = env_at(
        Variant::FourWallColours,
        Revision::Training,
        150.0,
        150.0,
        theta,
    );
    assert!([3, 5].contains(&colour_codes(&env)[6]));
    assert!((distances_units(&env)[6] - 149.0 * 2f64.sqrt()).abs() < 1e-9);
}

#[test]
fn ray_parallel_to_a_wall_passes_it() {
    // Heading exactly East one unit above the South wall face: ray 6 is parallel to it and must
    // reach the East wall.
    for rev in BOTH {
        let env = env_at(Variant::FourWallColours, rev, 100.0, 2.0, 0.0);
        assert_eq!(colour_codes(&env)[6], 1, "East wall is red");
        assert!((distances_units(&env)[6] - 199.0).abs() < 1e-6);
    }
}

#[test]
fn poster_covers_its_wall_and_blocks_movement() {
    // Straight at the poster's edge (x = 175) and just past it.
    let inside = env_at(
        Variant::NorthPoster,
        Revision::Training,
        174.999,
        150.0,
        PI / 2.0,
    );
    assert_eq!(colour_codes(&inside)[6], 4);
    assert!((distances_units(&inside)[6] - 148.0).abs() < 1e-9);
    let outside = env_at(
        Variant::NorthPoster,
        Revision::Training,
        175.001,
        150.0,
        PI / 2.0,
    );
    assert_eq!(colour_codes(&outside)[6], 1);
    assert!((distances_units(&outside)[6] - 149.0).abs() < 1e-9);
    // Walking into it: stop 1 unit before y = 298 instead of before y = 299.
    let mut env = env_at(
        Variant::NorthPoster,
        Revision::Training,
        150.0,
        290.0,
        PI / 2.0,
    );
    let o = env.step(Action::Forward);
    assert_eq!(o.collision, Some(Obstacle::Poster));
    assert!((env.pose().y - 297.0).abs() < 1e-9);
    let mut plain = env_at(
        Variant::OneWallColour,
        Revision::Training,
        150.0,
        290.0,
        PI / 2.0,
    );
    let o = plain.step(Action::Forward);
    assert_eq!(o.collision, Some(Obstacle::Wall(Side::North)));
    assert!((plain.pose().y - 298.0).abs() < 1e-9);
}

#[test]
fn oblique_stop_is_measured_along_the_heading() {
    // 45° into the West wall from 5 units away: the hit is 5√2 along the heading, the agent
    // stops 1 unit before it along the heading, i.e. 1/√2 from the wall face.
    let theta = 3.0 * PI / 4.0;
    let mut env = env_at(
        Variant::OneWallColour,
        Revision::Training,
        6.0,
        150.0,
        theta,
    );
    env.step(Action::Forward);
    assert!(
        (env.pose().x - (1.0 + 0.5f64.sqrt())).abs() < 1e-9,
        "{}",
        env.pose().x
    );
}

#[test]
fn platform_stops_the_agent_from_every_side() {
    let cases = [
        ((235.0, 70.0, 0.0), (239.0, 70.0)),
        ((265.0, 70.0, PI), (261.0, 70.0)),
        ((250.0, 85.0, -PI / 2.0), (250.0, 81.0)),
        ((250.0, 55.0, PI / 2.0), (250.0, 59.0)),
        ((239.5, 70.0, 0.0), (239.5, 70.0)),
    ];
    for ((x, y, th), (ex, ey)) in cases {
        let mut env = env_at(Variant::NorthPoster, Revision::Training, x, y, th);
        let o = env.step(Action::Forward);
        assert_eq!(
            (o.reward, o.done, o.collision),
            (1.0, true, Some(Obstacle::Goal)),
            "{x},{y}"
        );
        assert!(
            (env.pose().x - ex).abs() < 1e-9 && (env.pose().y - ey).abs() < 1e-9,
            "{:?}",
            env.pose()
        );
    }
    // The platform is invisible: rays pass through it.
    let env = env_at(
        Variant::FourWallColours,
        Revision::Training,
        200.0,
        70.0,
        0.0,
    );
    assert!((distances_units(&env)[6] - 99.0).abs() < 1e-9);
}

#[test]
fn turns_wrap_the_heading_and_unwrapped_starts_stay_verbatim() {
    let mut env = env_at(Variant::NorthPoster, Revision::Training, 150.0, 150.0, 3.1);
    env.step(Action::TurnLeft);
    assert!((env.pose().theta - (3.3 - 2.0 * PI)).abs() < 1e-15);
    env.step(Action::TurnRight);
    env.step(Action::TurnRight);
    assert!((env.pose().theta - 2.9).abs() < 1e-12);
    let mut env = env_at(Variant::NorthPoster, Revision::Training, 150.0, 150.0, -3.1);
    env.step(Action::TurnRight);
    assert!((env.pose().theta - (2.0 * PI - 3.3)).abs() < 1e-15);

    let mut env = env_at(Variant::NorthPoster, Revision::Training, 150.0, 150.0, 7.0);
    env.step(Action::Nothing);
    assert_eq!(env.pose().theta, 7.0, "no-op keeps the unwrapped heading");
    env.step(Action::Forward);
    assert_eq!(env.pose().theta, 7.0, "moving keeps it too");
    let aux = reference_aux_vector(&env);
    assert!(
        (aux[2] - (7.0 - 2.0 * PI) / PI).abs() < 1e-12,
        "AD(E) uses θ mod 2π"
    );
    env.step(Action::TurnLeft);
    assert!((env.pose().theta - (7.2 - 2.0 * PI)).abs() < 1e-12);
}

#[test]
fn episodes_time_out_on_step_202() {
    let mut env = env_at(Variant::NorthPoster, Revision::Training, 100.0, 200.0, 1.0);
    for t in 1..=202 {
        let o = env.step(Action::Nothing);
        assert_eq!(o.done, t == 202, "step {t}");
        assert_eq!(o.reward, 0.0);
    }
    // A goal on step 202 still pays 1.
    let mut env = env_at(Variant::NorthPoster, Revision::Training, 235.0, 70.0, 0.0);
    for _ in 0..201 {
        env.step(Action::Nothing);
    }
    let o = env.step(Action::Forward);
    assert_eq!((o.reward, o.done), (1.0, true));
}

fn shaped(reward: RewardShaping, revision: Revision, x: f64, y: f64, theta: f64) -> MazeEnv {
    let mut config = EnvConfig::new(Variant::NorthPoster.layout());
    config.reward = reward;
    config.revision = revision;
    let mut env = MazeEnv::new(config, 0);
    env.start_episode(Pose { x, y, theta });
    env
}

#[test]
fn distance_reward_grows_towards_the_goal_and_is_lost_on_bumps() {
    let mut env = shaped(
        RewardShaping::PAPER_DISTANCE,
        Revision::Training,
        150.0,
        150.0,
        0.0,
    );
    let o = env.step(Action::Nothing);
    let d = (100.0f64 * 100.0 + 80.0 * 80.0).sqrt();
    assert!((o.reward - 0.0015 * (MAX_GOAL_DIST - d) / MAX_GOAL_DIST).abs() < 1e-15);
    let o2 = env.step(Action::Forward);
    assert!(o2.reward > o.reward, "closer to the goal pays more");
    assert!(o2.reward < 0.0015);

    for (rev, kept) in [(Revision::Training, false), (Revision::PpoAux, true)] {
        let mut env = shaped(RewardShaping::PAPER_DISTANCE, rev, 2.0, 150.0, PI);
        let o = env.step(Action::Forward);
        assert_eq!(o.collision, Some(Obstacle::Wall(Side::West)));
        assert!(o.bonus > 0.0);
        assert_eq!(o.reward == o.bonus, kept, "{rev:?}");
        assert_eq!(o.reward == 0.0, !kept, "{rev:?}");
    }
    let mut env = shaped(
        RewardShaping::PAPER_DISTANCE,
        Revision::Training,
        235.0,
        70.0,
        0.0,
    );
    assert_eq!(
        env.step(Action::Forward).reward,
        1.0,
        "the goal reward replaces the bonus"
    );
}

#[test]
fn explore_bonus_pays_once_per_cell_including_the_start_cell() {
    let mut env = shaped(
        RewardShaping::PAPER_EXPLORE,
        Revision::Training,
        55.0,
        150.0,
        0.0,
    );
    assert_eq!(
        env.step(Action::Nothing).reward,
        0.01,
        "start cell, without moving"
    );
    assert_eq!(env.step(Action::Nothing).reward, 0.0);
    assert_eq!(
        env.step(Action::Forward).reward,
        0.01,
        "x 55 → 65 enters a new column"
    );
    let mut back = 0.0;
    for _ in 0..16 {
        env.step(Action::TurnLeft);
    }
    for _ in 0..2 {
        back += env.step(Action::Forward).reward;
    }
    assert!(env.pose().x < 60.0, "{:?}", env.pose());
    assert_eq!(back, 0.0, "the start cell was already visited");
    env.start_episode(Pose {
        x: 55.0,
        y: 150.0,
        theta: 0.0,
    });
    assert_eq!(
        env.step(Action::Nothing).reward,
        0.01,
        "the map is cleared at reset"
    );

    // The bonus of a wall-bump step is lost but the cell stays marked.
    let mut env = shaped(
        RewardShaping::PAPER_EXPLORE,
        Revision::Training,
        2.5,
        150.0,
        PI,
    );
    let o = env.step(Action::Forward);
    assert_eq!((o.bonus, o.reward), (0.01, 0.0));
    assert_eq!(env.step(Action::Nothing).reward, 0.0);
}

#[test]
fn batched_env_is_deterministic_and_matches_single_envs() {
    let config = EnvConfig::new(Variant::NorthPoster.layout());
    let tasks = [
        AuxTask::GoalDistance,
        AuxTask::FacedWall,
        AuxTask::TerminalPrediction,
    ];
    let run = |seed: u32| {
        let mut b = BatchedEnv::new(config, 8, seed, &tasks).unwrap();
        let mut rng = mwm_pipe::maze::rng::FastRng::new(5);
        let mut trace = (b.obs.clone(), vec![], vec![]);
        for _ in 0..600 {
            let actions: Vec<Action> = (0..8).map(|_| Action::ALL[rng.below(4) as usize]).collect();
            b.step(&actions);
            trace.0.extend_from_slice(&b.obs);
            trace.1.extend_from_slice(&b.aux);
            trace
                .2
                .extend(b.finished.iter().map(|e| (e.env, e.length, e.success)));
        }
        trace
    };
    let a = run(3);
    assert_eq!(a, run(3));
    assert_ne!(a.0, run(4).0);
    assert!(
        !a.2.is_empty(),
        "600 random steps finish some 202-step episodes"
    );

    // Env r's first start is NumPy's after seed(seed + r).
    let b = BatchedEnv::new(config, 4, 10, &[]).unwrap();
    for (r, env) in b.envs().iter().enumerate() {
        let want = mwm_pipe::maze::starts::sampled_starts(10 + r as u32, 1)[0];
        assert_eq!(env.pose(), want);
        assert_eq!(&b.obs[r * 24..(r + 1) * 24], env.observation());
    }
}

#[test]
fn batched_env_terminal_prediction_and_auto_reset() {
    let config = EnvConfig::new(Variant::NorthPoster.layout());
    let mut b = BatchedEnv::new(
        config,
        2,
        0,
        &[AuxTask::TerminalPrediction, AuxTask::QuadrantPosition],
    )
    .unwrap();
    for t in 1..=202u32 {
        b.step(&[Action::Nothing, Action::Nothing]);
        if t < 202 {
            assert_eq!(
                b.aux[0],
                (f64::from(t) / 200.0) as f32,
                "elapsed / initial mean 200"
            );
            assert!(!b.done[0]);
        } else {
            assert!(b.done.iter().all(|&d| d));
            assert_eq!(
                b.aux[0], 0.0,
                "0 on the terminal step: the env has already reset"
            );
            assert_eq!(b.finished.len(), 2);
            assert!(b
                .finished
                .iter()
                .all(|e| e.length == 202 && !e.success && e.ret == 0.0));
            let fresh = b.envs()[0].observation();
            assert_eq!(
                &b.obs[..24],
                fresh,
                "the buffer holds the new episode's first observation"
            );
        }
    }
    // Mean of the deque [200, 202, 202] now normalises TP.
    b.step(&[Action::Nothing, Action::Nothing]);
    assert_eq!(b.aux[0], (1.0 / (604.0 / 3.0)) as f32);
    assert!(BatchedEnv::new(config, 2, 0, &[AuxTask::ExploreBonus]).is_err());
}

#[test]
fn other_wall_colour_and_poster_options_of_section_a3() {
    use mwm_pipe::maze::{Layout, WallColours};
    let layout = Layout {
        walls: WallColours::ThreeAsymmetric,
        poster: Some(Side::South),
    };
    let mut env = MazeEnv::new(EnvConfig::new(layout), 0);
    env.start_episode(Pose {
        x: 150.0,
        y: 150.0,
        theta: -PI / 2.0,
    });
    // wall_colors 3.5 = [red, red, green, blue] for E, N, W, S; the poster hangs on the blue South wall.
    assert_eq!(colour_codes(&env), vec![3, 3, 3, 3, 4, 4, 4, 4, 4, 3, 3, 3]);
    assert!((distances_units(&env)[6] - 148.0).abs() < 1e-9);
    env.start_episode(Pose {
        x: 150.0,
        y: 150.0,
        theta: PI,
    });
    assert_eq!(colour_codes(&env), vec![2; 12], "West is green");
    let c = mwm_pipe::agent::params::TrainParams {
        variant: Variant::OneWallColour,
        wall_colors: Some(3.0),
        ..Default::default()
    }
    .to_config()
    .unwrap();
    assert_eq!(
        c.env_config().layout.walls.colours()[1],
        mwm_pipe::maze::Colour::Green
    );
}
