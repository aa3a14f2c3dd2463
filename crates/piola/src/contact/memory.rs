//! Narrow-phase memory: the contacts a pair of rigid bodies had when the
//! narrow phase last ran on it, carried along with the bodies while
//! neither has moved enough to bring another sample within reach.
//!
//! A resting pile spends a sixth of its step testing samples against
//! signed distance fields that give the same answer as the step before.
//! When a rigid pair's narrow phase runs, it looks [`REUSE_SLACK`] beyond
//! the margin of the step, and the poses of both bodies are remembered
//! with the contacts it found. A later step uses them instead while the
//! two bodies together have moved (a bound on how far any point of either
//! moved: `|dx| + |dR|_F r` for a body of bounding radius `r`) no more than
//! that slack plus the shrinking of the margin since: every sample now
//! within the margin was then within the remembered reach, so it is among
//! the remembered contacts, unless the narrow phase left it out as implied
//! by its neighbours or coincident with another contact. Each contact is
//! carried along: the centre of its sample rigidly with the sample's body,
//! its normal and the surface point under the centre with the other body,
//! and its gap and point measured again from them as the narrow phase
//! measures them. That is exact against a flat face (the stacks of the
//! tests agree with a fresh narrow phase to 2e-16 m) and off by `O(s^2 /
//! rho)` against a surface of curvature radius `rho` for a motion `s`.
//! What it does not redo is the choice of which samples make contacts:
//! until the pair moves by the slack, a sample the narrow phase left out as
//! implied stays out, and one it kept stays in.
//!
//! A checkpoint holds the memory ([`ContactCarry`]), so a run that saves,
//! one that does not, and one resumed from the save take the same steps.

use rustc_hash::FxHashMap;

use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::world::Model;

use super::detection::Candidate;
use super::solver::ContactSolver;

/// How much further (m) than the step's margin a rigid pair's contacts
/// are sought, which is how far the pair may move before they are sought
/// again: a tenth of the detection slop, so the contacts it adds are few
/// and far from acting.
pub(super) const REUSE_SLACK: f64 = 1e-5;

/// Where a rigid pair's narrow phase ran, and what it found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairMemory<const D: usize> {
    /// Positions and rotations of the pair's first and second body.
    pub poses: [(Vector<D>, Matrix<D>); 2],
    /// The margin the contacts were sought within.
    pub reach: f64,
    /// The contacts, in the candidate store.
    pub range: (u32, u32),
}

/// Everything the contact solver carries from one step into the next: what
/// a checkpoint holds besides the State, so that a resumed run, and the run
/// that saved, continue exactly as if nothing had been saved.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactCarry<const D: usize> {
    /// Per contact of the last step, its identity (body a, body b, sample
    /// of a) and the impulse the next step starts from (warm start).
    pub warm_start: Vec<((u32, u32, u32), Vector<D>)>,
    /// The narrow-phase memory: per rigid pair (sorted), where its narrow
    /// phase ran and the range of its contacts in `candidates`.
    pub pairs: Vec<((u32, u32), PairMemory<D>)>,
    pub candidates: Vec<Candidate<D>>,
}

/// The remembered pairs of the last step and those of this one.
#[derive(Debug, Clone, Default)]
pub(super) struct NarrowPhaseMemory<const D: usize> {
    pairs: FxHashMap<(u32, u32), PairMemory<D>>,
    candidates: Vec<Candidate<D>>,
    next_pairs: FxHashMap<(u32, u32), PairMemory<D>>,
    next_candidates: Vec<Candidate<D>>,
    /// Pairs whose contacts the last step carried along.
    pub reused: usize,
}

impl<const D: usize> NarrowPhaseMemory<D> {
    /// What the next step will reuse, into `carry`: its pairs sorted, and
    /// their contacts.
    pub fn save(&self, carry: &mut ContactCarry<D>) {
        carry.pairs = self.next_pairs.iter().map(|(k, m)| (*k, *m)).collect();
        carry.pairs.sort_unstable_by_key(|p| p.0);
        carry.candidates.clone_from(&self.next_candidates);
    }

    /// Makes `pairs` and `candidates` (from [`Self::save`]) what the next
    /// step reuses.
    pub fn restore(&mut self, pairs: &[((u32, u32), PairMemory<D>)], candidates: &[Candidate<D>]) {
        self.next_pairs.clear();
        self.next_pairs.extend(pairs.iter().copied());
        self.next_candidates.clear();
        self.next_candidates.extend_from_slice(candidates);
    }

    /// Last step's pairs become the ones to reuse.
    fn begin_step(&mut self) {
        std::mem::swap(&mut self.pairs, &mut self.next_pairs);
        std::mem::swap(&mut self.candidates, &mut self.next_candidates);
        self.next_pairs.clear();
        self.next_candidates.clear();
        self.reused = 0;
    }
}

impl<const D: usize> ContactSolver<D>
where
    Dim<D>: Spatial<D>,
{
    pub(super) fn begin_narrow_phase(&mut self) {
        self.memory.begin_step();
    }

    /// The contacts of rigid bodies `i` and `j` into the candidates: the
    /// remembered ones carried along when neither body moved too far since
    /// they were found, else the narrow phase's (remembered for the next
    /// steps).
    pub(super) fn rigid_pair_contacts(&mut self, model: &Model<D>, i: u32, j: u32) {
        let reach = self.bodies[i as usize].reach + self.bodies[j as usize].reach;
        let start = self.candidates.len();
        let next_start = self.memory.next_candidates.len() as u32;
        let remembered = self.memory.pairs.get(&(i, j)).copied().filter(|memory| {
            let moved =
                self.moved(model, i, &memory.poses[0]) + self.moved(model, j, &memory.poses[1]);
            // Written so that a NaN (an unbounded shape that moved) refuses.
            moved + reach <= memory.reach
        });
        let memory = match remembered {
            Some(memory) => {
                for k in memory.range.0 as usize..memory.range.1 as usize {
                    let c = self.memory.candidates[k];
                    self.memory.next_candidates.push(c);
                    let carried = self.carried(model, c, i, &memory.poses);
                    self.candidates.push(carried);
                }
                if memory.range.1 > memory.range.0 {
                    self.bodies[i as usize].in_contact = true;
                    self.bodies[j as usize].in_contact = true;
                }
                self.memory.reused += 1;
                memory
            }
            None => {
                self.narrow_phase(model, i, j, REUSE_SLACK);
                self.memory
                    .next_candidates
                    .extend_from_slice(&self.candidates[start..]);
                let pose = |k: u32| (self.bodies[k as usize].position, self.rotations[k as usize]);
                PairMemory {
                    poses: [pose(i), pose(j)],
                    reach: reach + REUSE_SLACK,
                    range: (0, 0),
                }
            }
        };
        let range = (next_start, self.memory.next_candidates.len() as u32);
        self.memory
            .next_pairs
            .insert((i, j), PairMemory { range, ..memory });
    }

    /// A bound on how far any point of rigid body `k` has moved since it
    /// was at `pose` (zero when it has not moved at all, as a static body).
    fn moved(&self, model: &Model<D>, k: u32, pose: &(Vector<D>, Matrix<D>)) -> f64 {
        let (position, rotation) = (self.bodies[k as usize].position, self.rotations[k as usize]);
        if position == pose.0 && rotation == pose.1 {
            return 0.0;
        }
        let radius = Self::collider_of(model, k).map_or(0.0, |c| c.bounding_radius);
        (position - pose.0).norm() + (rotation - pose.1).norm() * radius
    }

    /// Candidate `c`, found when the pair (`i`, other) was at `poses`,
    /// carried along with the bodies to where they are now.
    fn carried(
        &self,
        model: &Model<D>,
        c: Candidate<D>,
        i: u32,
        poses: &[(Vector<D>, Matrix<D>); 2],
    ) -> Candidate<D> {
        let radius =
            Self::collider_of(model, c.a).map_or(0.0, |k| k.samples[c.feature as usize].radius);
        let then = |k: u32| if k == i { &poses[0] } else { &poses[1] };
        let carry = |k: u32, x: &Vector<D>| {
            let (position, rotation) = then(k);
            self.bodies[k as usize].position
                + self.rotations[k as usize] * rotation.tr_mul(&(x - position))
        };
        // The sample's centre, and the point of b's surface nearest to it.
        let centre = c.point + c.normal * radius;
        let surface = carry(c.b, &(centre - c.normal * (c.gap + radius)));
        let centre = carry(c.a, &centre);
        let normal = self.rotations[c.b as usize] * then(c.b).1.tr_mul(&c.normal);
        Candidate {
            point: centre - normal * radius,
            normal,
            gap: normal.dot(&(centre - surface)) - radius,
            ..c
        }
    }
}
