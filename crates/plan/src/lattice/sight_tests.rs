//! Rule S's sightings on plans for a local radio: well formed, and
//! implied by the robot's own entries in every order of execution tried.

use super::sight::{SIGHT_PAST_M, SIGHT_SHORT_M};
use super::tests::{execute, input, paper, random_instance};
use super::*;
use rand::SeedableRng;
use swarmform_core::Stage;

#[test]
fn what_a_robot_may_meet_by_looking_is_implied_by_its_own_entries() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (starts, targets, _) = paper();
    let mut instances = vec![(starts, targets)];
    instances.extend((0..30).map(|_| random_instance(&mut rng)));
    let mut implied = 0;
    let mut kinds = (0, 0);
    let cases = instances.iter().flat_map(|i| [(i, false), (i, true)]);
    for (trial, ((starts, targets), follow)) in cases.enumerate() {
        let local = LatticeInput {
            follow,
            sight: Some(0.5),
            ..input(starts, targets)
        };
        let plan = plan_lattice(&local).unwrap();
        for (i, r) in plan.robots.iter().enumerate() {
            for s in &r.seen {
                let list = if s.turn { &r.turn_after } else { &r.after };
                assert!(
                    list[s.at as usize].contains(&s.wait),
                    "trial {trial} robot {i}"
                );
                let (j, f) = (s.wait.index as usize, s.from as usize);
                let other = &plan.robots[s.wait.robot as usize].path;
                // The way: its path from `from` on, ending where looking
                // stops on its last leg.
                let on = s.wait.progress().1 != Stage::Reached;
                let (leg, end) = if on {
                    kinds.1 += 1;
                    assert!(s.implied as usize <= j && f <= j);
                    let (a, b) = (other[j], other[j + 1]);
                    ((a, b), a + (b - a) * (SIGHT_PAST_M / a.dist(b)))
                } else {
                    kinds.0 += 1;
                    assert_eq!(s.wait.progress().1, Stage::Reached);
                    assert!((s.implied as usize) < j && f < j);
                    let (a, b) = (other[j - 1], other[j]);
                    ((a, b), b - (b - a) * (SIGHT_SHORT_M / a.dist(b)))
                };
                assert!(f >= s.implied as usize);
                assert!(leg.0.dist(leg.1) > SIGHT_PAST_M);
                let (last, path) = s.route.split_last().unwrap();
                assert_eq!(path, &other[f..j + usize::from(on)]);
                assert!(last.dist(end) < 1e-9, "{last:?} {end:?}");
                let stand = r.path[s.at as usize - usize::from(!s.turn)];
                assert!(s.route.iter().all(|q| q.dist(stand) <= 0.5 + 1e-9));
                implied += usize::from(s.implied > 0);
            }
        }
        for seed in 0..5 {
            assert!(execute(&plan, seed), "trial {trial} seed {seed} deadlocked");
        }
    }
    // Some implications are not trivial (index 0 is), and both kinds of
    // wait are looked for.
    assert!(implied > 20, "{implied}");
    assert!(kinds.0 > 100 && kinds.1 > 20, "{kinds:?}");
}
