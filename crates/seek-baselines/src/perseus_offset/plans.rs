//! The plans behind the offset frame's set (`continuations = true`): how each alpha was
//! made, so that decisions can search every plan the set's plans continue with.
//!
//! An alpha a backup makes is the cost of the conditional plan "step by `delta`, then
//! follow alpha `i_z` of the stage before after outcome `z`" (the module docs of
//! `perseus_offset`). The set keeps the alpha, not the `i_z`, and the stage after drops
//! most of them, so a decision that takes the first step of the best plan and decides
//! afresh after it may find none of that plan's continuations in the set: its promise,
//! `b . alpha = 1 + sum_z P(z) b_z . alpha_z`, then does not hold, and on no-hit paths the
//! decisions can loop. Kept here is every plan node reached from the set: an initial plan
//! (nodes `0..initial`, the set's first alphas in every stage) or a made one, its step and
//! its continuation for each outcome, every child an earlier node. The vectors of all the
//! nodes, recomputed child first with the backup's own arithmetic (the set's own alphas
//! come back to the bit, checked when a file is read), are a set closed under
//! continuations: at a belief where a decision takes a backup's plan `alpha`, every
//! `alpha_z` is in it, so the set's value after the step is at most `b_z . alpha_z`, and
//! the value expected after the step at least one lower than before it. Two exceptions:
//! the walls (a continuation whose first step would leave the grid from where the robot
//! stands is passed over, `plan_step`), and the initial plans, "walk to an offset, then
//! spiral", whose continuations (walk to an odd offset, or spiral on from the middle) are
//! not plans of the set.
//!
//! After every stage the nodes no alpha of the set reaches are dropped, the others keeping
//! their order (creation order, children first), so the closure and its order do not
//! depend on when a solve was paused.

use std::sync::OnceLock;

use super::OffsetSets;

/// The plan nodes reached from the set, and the node of each of its alphas.
#[derive(Debug)]
pub(crate) struct Plans {
    /// The initial plans: nodes `0..initial`.
    initial: usize,
    /// Outcomes per step.
    outcomes: usize,
    /// The first step `(dx, dy)` of made node `initial + k`, at `k`.
    steps: Vec<(i8, i8)>,
    /// The continuation of made node `initial + k` after outcome `z`, at
    /// `k * outcomes + z`: an earlier node.
    next: Vec<u32>,
    /// The node of each alpha of the set, in set order.
    of_set: Vec<u32>,
    /// Every node's vector over the offsets, in node order, computed on first use.
    vectors: OnceLock<Vec<f64>>,
}

/// How the alphas of a stage's new set came to be there, gathered while it runs.
#[derive(Debug)]
pub(crate) struct StageLinks {
    /// The node of each alpha of the new set so far: an old node, or `made` `k` as
    /// `u32::MAX - k` until the stage ends.
    of_set: Vec<u32>,
    /// The stage's backups: step and the old nodes continued with.
    made: Vec<((i8, i8), Vec<u32>)>,
}

impl Plans {
    /// The plans of the initial set: its `initial` alphas, each its own node.
    pub(crate) fn new(initial: usize, outcomes: usize) -> Self {
        Self {
            initial,
            outcomes,
            steps: Vec::new(),
            next: Vec::new(),
            of_set: (0..initial as u32).collect(),
            vectors: OnceLock::new(),
        }
    }

    /// Nodes kept: the initial plans and the made ones.
    pub(crate) fn node_count(&self) -> usize {
        self.initial + self.steps.len()
    }

    /// The node of each alpha of the set.
    pub(crate) fn of_set(&self) -> &[u32] {
        &self.of_set
    }

    /// The made nodes' steps, in node order.
    pub(crate) fn steps(&self) -> &[(i8, i8)] {
        &self.steps
    }

    /// The made nodes' continuations, `outcomes` per node, in node order.
    pub(crate) fn next(&self) -> &[u32] {
        &self.next
    }

    /// Plans read from a file: checked for shape only (every continuation an earlier
    /// node, every alpha's node one of them); the vectors are checked against the set's
    /// alphas by the caller.
    ///
    /// # Errors
    /// What is out of shape, with the numbers.
    pub(crate) fn from_parts(
        initial: usize,
        outcomes: usize,
        steps: Vec<(i8, i8)>,
        next: Vec<u32>,
        of_set: Vec<u32>,
        alphas: usize,
    ) -> Result<Self, String> {
        if next.len() != steps.len() * outcomes {
            return Err(format!(
                "its plans hold {} continuations for {} made plans of {outcomes} outcomes",
                next.len(),
                steps.len()
            ));
        }
        if let Some(k) = (0..steps.len()).find(|&k| {
            next[k * outcomes..(k + 1) * outcomes]
                .iter()
                .any(|&c| c as usize >= initial + k)
        }) {
            return Err(format!(
                "its plan {} continues with a plan not made before it",
                initial + k
            ));
        }
        if let Some(&(dx, dy)) = steps.iter().find(|(dx, dy)| dx.abs() > 1 || dy.abs() > 1) {
            return Err(format!("its plans hold the step ({dx}, {dy}), not a move"));
        }
        let nodes = initial + steps.len();
        if of_set.len() != alphas || of_set.iter().any(|&n| n as usize >= nodes) {
            return Err(format!(
                "its plans name {} alphas' plans among {nodes}, the set has {alphas} alphas",
                of_set.len()
            ));
        }
        Ok(Self {
            initial,
            outcomes,
            steps,
            next,
            of_set,
            vectors: OnceLock::new(),
        })
    }

    /// A stage's links, begun: its new set starts with the initial plans.
    pub(crate) fn begin_stage(&self) -> StageLinks {
        StageLinks {
            of_set: (0..self.initial as u32).collect(),
            made: Vec::new(),
        }
    }

    /// The stage's new set in place of the old: its made nodes added, and the nodes no
    /// alpha of it reaches dropped (the others in their order).
    pub(crate) fn end_stage(&mut self, links: StageLinks) {
        let base = self.node_count() as u32;
        for (step, next) in links.made {
            self.steps.push(step);
            self.next.extend(next);
        }
        self.of_set = links
            .of_set
            .into_iter()
            .map(|n| {
                if n > u32::MAX / 2 {
                    base + (u32::MAX - n)
                } else {
                    n
                }
            })
            .collect();
        self.prune();
    }

    /// Drops the nodes no alpha of the set reaches, renumbering the rest in order.
    fn prune(&mut self) {
        let nodes = self.node_count();
        let mut reached = vec![false; nodes];
        reached[..self.initial].fill(true);
        for &n in &self.of_set {
            reached[n as usize] = true;
        }
        // A child is always an earlier node: one sweep down marks them all.
        for n in (self.initial..nodes).rev() {
            if reached[n] {
                let k = n - self.initial;
                for &c in &self.next[k * self.outcomes..(k + 1) * self.outcomes] {
                    reached[c as usize] = true;
                }
            }
        }
        let mut renumbered = vec![u32::MAX; nodes];
        let mut kept = 0u32;
        for (n, new) in renumbered.iter_mut().enumerate() {
            if reached[n] {
                *new = kept;
                kept += 1;
            }
        }
        if kept as usize == nodes {
            self.vectors = OnceLock::new();
            return;
        }
        let (mut steps, mut next) = (Vec::new(), Vec::new());
        for k in 0..self.steps.len() {
            if reached[self.initial + k] {
                steps.push(self.steps[k]);
                next.extend(
                    self.next[k * self.outcomes..(k + 1) * self.outcomes]
                        .iter()
                        .map(|&c| renumbered[c as usize]),
                );
            }
        }
        self.steps = steps;
        self.next = next;
        for n in &mut self.of_set {
            *n = renumbered[*n as usize];
        }
        self.vectors = OnceLock::new();
    }

    /// Every node's vector, in node order (`len` values each): the initial plans from
    /// `initial_alphas`, each made node by `continue_with(step, children)`.
    pub(crate) fn vectors(
        &self,
        len: usize,
        initial_alphas: &[f64],
        continue_with: impl Fn((isize, isize), &[&[f64]]) -> Vec<f64>,
    ) -> &[f64] {
        self.vectors.get_or_init(|| {
            let mut all = Vec::with_capacity(self.node_count() * len);
            all.extend_from_slice(&initial_alphas[..self.initial * len]);
            for (k, &(dx, dy)) in self.steps.iter().enumerate() {
                let alpha = {
                    let children: Vec<&[f64]> = self.next
                        [k * self.outcomes..(k + 1) * self.outcomes]
                        .iter()
                        .map(|&c| &all[c as usize * len..(c as usize + 1) * len])
                        .collect();
                    continue_with((isize::from(dx), isize::from(dy)), &children)
                };
                all.extend_from_slice(&alpha);
            }
            all
        })
    }
}

impl StageLinks {
    /// The new set's next alpha is the old set's alpha `i` (plans `old`).
    pub(crate) fn copy(&mut self, old: &Plans, i: usize) {
        self.of_set.push(old.of_set[i]);
    }

    /// The new set's next alpha is a backup: step `(dx, dy)`, then the old set's alpha
    /// `choice[z]` after outcome `z`.
    pub(crate) fn made(&mut self, old: &Plans, (dx, dy): (isize, isize), choice: &[usize]) {
        let k = self.made.len() as u32;
        let step = (
            i8::try_from(dx).expect("a move"),
            i8::try_from(dy).expect("a move"),
        );
        self.made
            .push((step, choice.iter().map(|&i| old.of_set[i]).collect()));
        self.of_set.push(u32::MAX - k);
    }
}

/// The plans behind an offset frame's set, and the decisions' set they close.
impl OffsetSets {
    /// Records, from here on, how each alpha of the set is made (`continuations = true`),
    /// so that decisions search the set closed under its plans' continuations.
    pub(crate) fn keep_plans(&mut self) {
        self.plans = Some(Plans::new(self.initial, self.outcomes));
    }

    /// The plans behind the set, where kept.
    pub(crate) fn plans(&self) -> Option<&Plans> {
        self.plans.as_ref()
    }

    /// What decisions search: the set closed under its plans' continuations where the plans
    /// are kept (every plan node's vector, in node order), else the set.
    pub(crate) fn decision_set(&self) -> &[f64] {
        match &self.plans {
            Some(plans) => plans.vectors(self.len, &self.alphas, |step, children| {
                self.continue_with(step, children)
            }),
            None => &self.alphas,
        }
    }

    /// Plans read back for the set (the made plans' steps and continuations, and the node
    /// of each alpha): kept when they give the set's alphas back to the bit.
    ///
    /// # Errors
    /// Plans out of shape, or the first alpha whose plan's vector is not the alpha.
    pub(crate) fn restore_plans(
        &mut self,
        steps: Vec<(i8, i8)>,
        next: Vec<u32>,
        of_set: Vec<u32>,
    ) -> Result<(), String> {
        let plans = Plans::from_parts(
            self.initial,
            self.outcomes,
            steps,
            next,
            of_set,
            self.alpha_count(),
        )?;
        self.plans = Some(plans);
        let closed = self.decision_set();
        let plans = self.plans.as_ref().expect("just set");
        for (i, &n) in plans.of_set().iter().enumerate() {
            let node = &closed[n as usize * self.len..(n as usize + 1) * self.len];
            let alpha = &self.alphas[i * self.len..(i + 1) * self.len];
            if node
                .iter()
                .zip(alpha)
                .any(|(a, b)| a.to_bits() != b.to_bits())
            {
                self.plans = None;
                return Err(format!(
                    "its plans do not give its alphas back: alpha {i}'s plan, {n}, is another vector"
                ));
            }
        }
        Ok(())
    }
}
