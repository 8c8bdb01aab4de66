//! A population rolled out at the evaluation phases ([`Rollouts`]): positions per phase,
//! knot values, the largest phase velocity and acceleration per column, and from them each
//! candidate's closed-form minimal duration and limit violations; [`SegmentSamples`] holds
//! the segment-by-segment evaluation (SIMD-dispatched) that fills it.

use nalgebra::DMatrix;

/// Which evaluation phases lie on which spline segment: what the sampled extremes of a
/// candidate's phase velocity and acceleration need (see [`Rollouts::duration`]).
#[derive(Clone, Debug)]
pub struct SegmentSamples {
    /// Knot spacing in phase, `1/(N−1)`.
    h: f64,
    /// Per segment, the first and last phase index on it (inclusive); `None` if none.
    ranges: Vec<Option<(usize, usize)>>,
    /// Phase of each evaluation point relative to the start of its segment.
    pub(super) tau: Vec<f64>,
}

impl SegmentSamples {
    pub(super) fn new(n_knots: usize, phases: &[f64]) -> Self {
        let segments = n_knots - 1;
        let h = 1.0 / segments as f64;
        let mut ranges: Vec<Option<(usize, usize)>> = vec![None; segments];
        let mut tau = Vec::with_capacity(phases.len());
        for (k, &s) in phases.iter().enumerate() {
            // The segment `eval_scalar` uses for this phase.
            let i = ((s.clamp(0.0, 1.0) * segments as f64).floor() as usize).min(segments - 1);
            tau.push(s - i as f64 * h);
            let r = ranges[i].get_or_insert((k, k));
            assert!(r.1 + 1 >= k, "phases must be sorted");
            r.1 = k;
        }
        SegmentSamples { h, ranges, tau }
    }

    /// Positions at the evaluation phases and the largest |q'| and |q''| over them, for
    /// every column (candidate × joint) at once. `q`, `v` and `a` hold the knot positions,
    /// phase velocities and phase accelerations knot by knot (`v[i·cols + c]`); `pos`
    /// receives the positions phase by phase (`pos[k·cols + c]`). On a segment the
    /// acceleration is linear, `q''(τ) = a_i + (a_{i+1} − a_i) τ/h`, so the spline is the
    /// cubic `q(τ) = q_i + v_i τ + a_i τ²/2 + (a_{i+1} − a_i) τ³/(6h)`: |q''| peaks at the
    /// segment's first or last phase, and q and q' are evaluated at each phase from four
    /// numbers per segment (instead of a row of the K-phase basis), vectorised over the
    /// columns.
    ///
    /// Dispatched at run time to the widest SIMD level the CPU has (`pulp`: AVX2 or
    /// AVX-512 on x86-64 where present, the baseline elsewhere). The arithmetic is
    /// element-wise, without fused multiply-adds (Rust never contracts `a * b + c`), so
    /// every level gives bit-identical results.
    pub(super) fn evaluate(
        &self,
        cols: usize,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        pos: &mut [f64],
        out: &mut Extremes,
    ) {
        /// The call as a `pulp` operation: `with_simd` is inlined into a function compiled
        /// for the detected level, and `evaluate_kernel` into it (a closure would not be).
        struct Op<'a> {
            seg: &'a SegmentSamples,
            cols: usize,
            knots: [&'a [f64]; 3],
            pos: &'a mut [f64],
            out: &'a mut Extremes,
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                let [q, v, a] = self.knots;
                self.seg.evaluate_kernel(self.cols, q, v, a, self.pos, self.out);
            }
        }
        pulp::Arch::new().dispatch(Op { seg: self, cols, knots: [q, v, a], pos, out });
    }

    /// [`Self::evaluate`]'s arithmetic, in blocks of `B` columns whose segment
    /// coefficients stay in registers while the segment's phases are run through (one store
    /// per position instead of six loads and two stores); the last `cols % B` columns one
    /// by one, with the same expressions.
    #[inline(always)]
    fn evaluate_kernel(
        &self,
        cols: usize,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        pos: &mut [f64],
        out: &mut Extremes,
    ) {
        const B: usize = 8;
        let inv_h = 1.0 / self.h;
        out.vel.clear();
        out.vel.resize(cols, 0.0);
        out.acc.clear();
        out.acc.resize(cols, 0.0);
        // `max` by comparison (the values are finite): f64::max's NaN rules cost four
        // extra instructions per element here.
        let max = |m: f64, x: f64| if x > m { x } else { m };
        let blocks = cols / B * B;
        for (i, r) in self.ranges.iter().enumerate() {
            let Some((f, l)) = *r else { continue };
            let (tf, tl) = (self.tau[f], self.tau[l]);
            let taus = &self.tau[f..=l];
            let column = |c: usize, vel: &mut f64, acc: &mut f64, pos: &mut [f64]| {
                let (q0, v0, a0, a1) =
                    (q[i * cols + c], v[i * cols + c], a[i * cols + c], a[(i + 1) * cols + c]);
                let da = (a1 - a0) * inv_h;
                let (hs, j6) = (0.5 * da, da / 6.0);
                *acc = max(max(*acc, (a0 + da * tf).abs()), (a0 + da * tl).abs());
                for (n, &t) in taus.iter().enumerate() {
                    *vel = max(*vel, (v0 + t * (a0 + hs * t)).abs());
                    pos[(f + n) * cols + c] = q0 + t * (v0 + t * (0.5 * a0 + t * j6));
                }
            };
            for c0 in (0..blocks).step_by(B) {
                let seg = i * cols + c0;
                let next = (i + 1) * cols + c0;
                let q0: [f64; B] = q[seg..seg + B].try_into().expect("block");
                let v0: [f64; B] = v[seg..seg + B].try_into().expect("block");
                let a0: [f64; B] = a[seg..seg + B].try_into().expect("block");
                let a1: [f64; B] = a[next..next + B].try_into().expect("block");
                let da: [f64; B] = std::array::from_fn(|m| (a1[m] - a0[m]) * inv_h);
                let hs: [f64; B] = std::array::from_fn(|m| 0.5 * da[m]);
                let j6: [f64; B] = std::array::from_fn(|m| da[m] / 6.0);
                let acc = &mut out.acc[c0..c0 + B];
                for m in 0..B {
                    acc[m] = max(max(acc[m], (a0[m] + da[m] * tf).abs()), (a0[m] + da[m] * tl).abs());
                }
                let mut vel: [f64; B] = out.vel[c0..c0 + B].try_into().expect("block");
                for (n, &t) in taus.iter().enumerate() {
                    let p: &mut [f64; B] =
                        (&mut pos[(f + n) * cols + c0..(f + n) * cols + c0 + B]).try_into().expect("block");
                    for m in 0..B {
                        vel[m] = max(vel[m], (v0[m] + t * (a0[m] + hs[m] * t)).abs());
                        p[m] = q0[m] + t * (v0[m] + t * (0.5 * a0[m] + t * j6[m]));
                    }
                }
                out.vel[c0..c0 + B].copy_from_slice(&vel);
            }
            for c in blocks..cols {
                let (mut vel, mut acc) = (out.vel[c], out.acc[c]);
                column(c, &mut vel, &mut acc, pos);
                (out.vel[c], out.acc[c]) = (vel, acc);
            }
        }
    }

    /// [`Self::evaluate`] fused with [`Rollouts::count_inside_box`] for `cands ≥ 8`
    /// candidates of `D` joints: the extremes of every column and, per candidate, the
    /// number of phases at which all its joints lie strictly inside the box
    /// `|q_j − center_j| < half_j` — without storing the positions. Candidates run in
    /// blocks of 8 (the last block ends at candidate `cands`, overlapping the one before
    /// it and writing the same values again); per block the segments, their phases and the
    /// joints, with the same expressions as [`Self::evaluate`] and `count_inside_box`, so
    /// every extreme and count has the same bits as theirs.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn evaluate_box<const D: usize>(
        &self,
        cands: usize,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        center: &[f64],
        half: &[f64],
        out: &mut Extremes,
        counts: &mut [f64],
    ) {
        struct Op<'a, const D: usize> {
            seg: &'a SegmentSamples,
            cands: usize,
            knots: [&'a [f64]; 3],
            boxed: [&'a [f64]; 2],
            out: &'a mut Extremes,
            counts: &'a mut [f64],
        }
        impl<const D: usize> pulp::WithSimd for Op<'_, D> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                let Op { seg, cands, knots: [q, v, a], boxed: [center, half], out, counts } = self;
                seg.evaluate_box_kernel::<D>(cands, q, v, a, center, half, out, counts);
            }
        }
        assert!(cands >= 8 && center.len() == D && half.len() == D && counts.len() == cands);
        pulp::Arch::new().dispatch(Op::<D> {
            seg: self,
            cands,
            knots: [q, v, a],
            boxed: [center, half],
            out,
            counts,
        });
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn evaluate_box_kernel<const D: usize>(
        &self,
        cands: usize,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        center: &[f64],
        half: &[f64],
        out: &mut Extremes,
        counts: &mut [f64],
    ) {
        const B: usize = 8;
        let cols = D * cands;
        let inv_h = 1.0 / self.h;
        out.vel.clear();
        out.vel.resize(cols, 0.0);
        out.acc.clear();
        out.acc.resize(cols, 0.0);
        let max = |m: f64, x: f64| if x > m { x } else { m };
        let inside = |q: f64, c: f64, h: f64| if (q - c).abs() < h { 1.0 } else { 0.0 };
        let load = |x: &[f64], i: usize, j: usize, c0: usize| -> [f64; B] {
            let at = i * cols + j * cands + c0;
            x[at..at + B].try_into().expect("block")
        };
        // Per block: per segment, chunks of at most P phases; per joint, its coefficients
        // and running maximum |q'| in registers while the chunk's phases are run through,
        // each phase's inside-the-box product kept per phase of the chunk.
        const P: usize = 16;
        let mut c0 = 0;
        while c0 < cands {
            let c0b = c0.min(cands - B);
            let mut vel = [[0.0f64; B]; D];
            let mut acc = [[0.0f64; B]; D];
            let mut count = [0.0f64; B];
            for (i, r) in self.ranges.iter().enumerate() {
                let Some((f, l)) = *r else { continue };
                let (tf, tl) = (self.tau[f], self.tau[l]);
                for taus in self.tau[f..=l].chunks(P) {
                    let mut all = [[1.0f64; B]; P];
                    for j in 0..D {
                        let (q0, v0, a0) = (load(q, i, j, c0b), load(v, i, j, c0b), load(a, i, j, c0b));
                        let a1 = load(a, i + 1, j, c0b);
                        let da: [f64; B] = std::array::from_fn(|m| (a1[m] - a0[m]) * inv_h);
                        let hs: [f64; B] = std::array::from_fn(|m| 0.5 * da[m]);
                        let j6: [f64; B] = std::array::from_fn(|m| da[m] / 6.0);
                        if taus.as_ptr() == self.tau[f..].as_ptr() {
                            let acc = &mut acc[j];
                            for m in 0..B {
                                acc[m] =
                                    max(max(acc[m], (a0[m] + da[m] * tf).abs()), (a0[m] + da[m] * tl).abs());
                            }
                        }
                        let (c, h) = (center[j], half[j]);
                        let mut vj = vel[j];
                        for (n, &t) in taus.iter().enumerate() {
                            let all = &mut all[n];
                            for m in 0..B {
                                vj[m] = max(vj[m], (v0[m] + t * (a0[m] + hs[m] * t)).abs());
                                let p = q0[m] + t * (v0[m] + t * (0.5 * a0[m] + t * j6[m]));
                                all[m] *= inside(p, c, h);
                            }
                        }
                        vel[j] = vj;
                    }
                    for all in &all[..taus.len()] {
                        for m in 0..B {
                            count[m] += all[m];
                        }
                    }
                }
            }
            for j in 0..D {
                let at = j * cands + c0b;
                out.vel[at..at + B].copy_from_slice(&vel[j]);
                out.acc[at..at + B].copy_from_slice(&acc[j]);
            }
            counts[c0b..c0b + B].copy_from_slice(&count);
            c0 += B;
        }
    }

    /// Phase velocity and acceleration at every evaluation phase of one column, from its
    /// knot values `v` and `a` (N each; the slow path, for counting violations).
    fn all(&self, v: Vec<f64>, a: Vec<f64>) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.ranges.iter().enumerate().flat_map(move |(i, r)| {
            let (a0, da, vi) = (a[i], (a[i + 1] - a[i]) / self.h, v[i]);
            r.map(|(f, l)| f..=l)
                .into_iter()
                .flatten()
                .map(move |k| (vi + self.tau[k] * (a0 + 0.5 * da * self.tau[k]), a0 + da * self.tau[k]))
        })
    }
}

/// Largest |q'| and |q''| over the K phases per column.
#[derive(Clone, Debug, Default)]
pub(super) struct Extremes {
    vel: Vec<f64>,
    acc: Vec<f64>,
}

/// A population rolled out (columns joint-major, `c = j·λ + k`: joint j of candidate k):
/// positions at the K phases (phase-major: one phase's values of all columns are
/// contiguous, and within them one joint's values of all candidates, so that a test over
/// the candidates runs down contiguous memory) and positions, phase velocities and phase
/// accelerations at the N knots (D·λ × N, so that one knot's values of all columns are
/// contiguous), with each column's largest |q'| and |q''| over the K phases, from which
/// [`Rollouts::duration`] follows.
#[derive(Clone, Debug)]
pub struct Rollouts {
    pub dof: usize,
    /// Number of candidates λ.
    pub(super) cands: usize,
    /// Number of columns (D·λ).
    pub(super) cols: usize,
    /// Positions at the K phases, `pos[k·cols + c]`.
    pub(super) pos: Vec<f64>,
    /// Positions at the knots, D·λ × N.
    pub knot_pos: DMatrix<f64>,
    /// Phase velocities at the knots, D·λ × N.
    pub knot_vel: DMatrix<f64>,
    /// Phase accelerations at the knots, D·λ × N.
    pub knot_acc: DMatrix<f64>,
    pub(super) segments: SegmentSamples,
    pub(super) extremes: Extremes,
    /// Scratch: the population transposed, D·λ × (N−2).
    pub(super) xt: DMatrix<f64>,
    /// Per candidate, the phases inside the space's counted box
    /// ([`ViaPointSpace::counting_box`](super::ViaPointSpace::counting_box)); empty if it
    /// has none.
    pub(super) box_counts: Vec<f64>,
}

impl Rollouts {
    /// Largest |q'| and |q''| over the K phases of candidate `cand`, joint `j`.
    fn extremes(&self, cand: usize, j: usize) -> (f64, f64) {
        let c = self.column(cand, j);
        (self.extremes.vel[c], self.extremes.acc[c])
    }

    /// The column of candidate `cand`, joint `j`.
    #[inline]
    fn column(&self, cand: usize, j: usize) -> usize {
        j * self.cands + cand
    }

    /// Per candidate, the number of phases at which all its joints lie strictly inside
    /// the box of the space that rolled it out, if it counts one
    /// ([`ViaPointSpace::counting_box`](super::ViaPointSpace::counting_box)):
    /// [`Self::count_inside_box`]'s values for that box.
    pub fn box_counts(&self) -> Option<&[f64]> {
        (self.box_counts.len() == self.cands && self.cands > 0).then_some(&self.box_counts[..])
    }

    /// Whether the positions at the phases are kept ([`Self::phase`], [`Self::position`]):
    /// not by a space that counts a box for populations of 8 candidates or more.
    pub fn has_positions(&self) -> bool {
        self.pos.len() == self.n_phases() * self.cols
    }

    /// Number of candidates λ.
    pub fn n_candidates(&self) -> usize {
        self.cands
    }

    /// Number of evaluation phases K.
    pub fn n_phases(&self) -> usize {
        self.segments.tau.len()
    }

    /// Closed-form minimal duration of candidate `cand` (see [`crate::trajectory::min_duration`]).
    pub fn duration(&self, cand: usize, v_max: &[f64], a_max: &[f64]) -> f64 {
        self.duration_and_violations(cand, v_max, a_max).0
    }

    /// [`Self::duration`] `T` and the number of limit violations at that `T` (|q̇| > v_max or
    /// |q̈| > a_max beyond rounding, over points and joints; by construction of `T` zero up
    /// to rounding — the reference's cost still counts them). The joints' largest |q'| and
    /// |q''| give `T`, and only a joint whose largest value exceeds the limit at `T` is
    /// scanned again.
    #[inline]
    pub fn duration_and_violations(&self, cand: usize, v_max: &[f64], a_max: &[f64]) -> (f64, usize) {
        const MAX_DOF: usize = 16;
        assert!(self.dof <= MAX_DOF, "at most {MAX_DOF} joints");
        let (mut vm, mut am) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        let (mut tv, mut ta2): (f64, f64) = (0.0, 0.0);
        for j in 0..self.dof {
            (vm[j], am[j]) = self.extremes(cand, j);
            tv = tv.max(vm[j] / v_max[j]);
            ta2 = ta2.max(am[j] / a_max[j]);
        }
        let t = tv.max(ta2.sqrt());
        (t, self.count_violations(cand, t, v_max, a_max, &vm, &am))
    }

    /// Number of limit violations of candidate `cand` with duration `t` at the K phases
    /// (|q̇| > v_max or |q̈| > a_max beyond rounding), over points and joints.
    pub fn violations(&self, cand: usize, t: f64, v_max: &[f64], a_max: &[f64]) -> usize {
        let (vm, am): (Vec<f64>, Vec<f64>) = (0..self.dof).map(|j| self.extremes(cand, j)).unzip();
        self.count_violations(cand, t, v_max, a_max, &vm, &am)
    }

    /// The violation count given each joint's largest |q'| (`vm`) and |q''| (`am`): only a
    /// joint whose largest value exceeds its limit at `t` is scanned.
    fn count_violations(
        &self,
        cand: usize,
        t: f64,
        v_max: &[f64],
        a_max: &[f64],
        vm: &[f64],
        am: &[f64],
    ) -> usize {
        let mut n = 0;
        let tol = 1.0 + 1e-9;
        for j in 0..self.dof {
            let (vl, al) = (v_max[j] * t * tol, a_max[j] * t * t * tol);
            if vm[j] > vl || am[j] > al {
                let c = self.column(cand, j);
                let (v, a) = (
                    self.knot_vel.row(c).iter().copied().collect(),
                    self.knot_acc.row(c).iter().copied().collect(),
                );
                n += self
                    .segments
                    .all(v, a)
                    .map(|(qv, qa)| usize::from(qv.abs() > vl) + usize::from(qa.abs() > al))
                    .sum::<usize>();
            }
        }
        n
    }

    /// The D joint positions of candidate `cand` at phase index `k`, joint by joint.
    #[inline]
    pub fn phase(&self, cand: usize, k: usize) -> impl ExactSizeIterator<Item = f64> + Clone + '_ {
        let row = &self.pos[k * self.cols..(k + 1) * self.cols];
        row[cand.min(row.len())..].iter().step_by(self.cands.max(1)).take(self.dof).copied()
    }

    /// The D joint positions of candidate `cand` at each of the K phases, in order.
    #[inline]
    pub fn phases(
        &self,
        cand: usize,
    ) -> impl Iterator<Item = impl ExactSizeIterator<Item = f64> + Clone + '_> + '_ {
        (0..self.n_phases()).map(move |k| self.phase(cand, k))
    }

    /// Position of candidate `cand`, joint `j`, at phase index `k`.
    pub fn position(&self, cand: usize, k: usize, j: usize) -> f64 {
        self.pos[k * self.cols + self.column(cand, j)]
    }

    /// For every candidate, the number of evaluation phases at which all its joints lie
    /// strictly inside the box `|q_j − center_j| < half_j`, into `counts` (one per
    /// candidate; exact small integers). One pass down each phase's joint rows, vectorised
    /// over the candidates (dispatched by `pulp` like `SegmentSamples::evaluate`).
    pub fn count_inside_box(&self, center: &[f64], half: &[f64], counts: &mut [f64]) {
        struct Op<'a> {
            ro: &'a Rollouts,
            center: &'a [f64],
            half: &'a [f64],
            counts: &'a mut [f64],
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                // Phase by phase (the positions stream through the cache once), blocks of
                // B candidates per phase; with n ≥ B the last block ends at candidate n,
                // overlapping the one before it and adding only to its new candidates.
                // Each count is a sum of exact 0s and 1s, so the order is immaterial.
                const B: usize = 8;
                let Op { ro, center, half, counts } = self;
                let (n, cols) = (ro.cands, ro.cols);
                counts.iter_mut().for_each(|c| *c = 0.0);
                let inside = |q: f64, c: f64, h: f64| if (q - c).abs() < h { 1.0 } else { 0.0 };
                if n < B {
                    for row in ro.pos.chunks_exact(cols) {
                        for (cand, out) in counts.iter_mut().enumerate() {
                            *out += center
                                .iter()
                                .zip(half)
                                .enumerate()
                                .map(|(j, (&c, &h))| inside(row[j * n + cand], c, h))
                                .product::<f64>();
                        }
                    }
                    return;
                }
                let block = |row: &[f64], c0: usize| -> [f64; B] {
                    let mut all = [1.0; B];
                    for (j, (&c, &h)) in center.iter().zip(half).enumerate() {
                        let q: &[f64; B] = row[j * n + c0..j * n + c0 + B].try_into().expect("block");
                        for m in 0..B {
                            all[m] *= inside(q[m], c, h);
                        }
                    }
                    all
                };
                let full = n / B * B;
                for row in ro.pos.chunks_exact(cols) {
                    for c0 in (0..full).step_by(B) {
                        let all = block(row, c0);
                        let out: &mut [f64; B] = (&mut counts[c0..c0 + B]).try_into().expect("block");
                        for m in 0..B {
                            out[m] += all[m];
                        }
                    }
                    if full < n {
                        let (c0, skip) = (n - B, B - (n - full));
                        let all = block(row, c0);
                        let out: &mut [f64; B] = (&mut counts[c0..c0 + B]).try_into().expect("block");
                        for m in 0..B {
                            out[m] += if m >= skip { all[m] } else { 0.0 };
                        }
                    }
                }
            }
        }
        assert_eq!(counts.len(), self.cands, "one count per candidate");
        assert!(center.len() == self.dof && half.len() == self.dof, "one box extent per joint");
        if self.cols == 0 {
            return;
        }
        pulp::Arch::new().dispatch(Op { ro: self, center, half, counts });
    }
}
