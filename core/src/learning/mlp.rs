//! The multilayer perceptron as plain `f32` arrays, and its forward pass for inference.
//!
//! A network of `layers` hidden layers of `width` units maps `inputs` standardised values
//! to `outputs` standardised values: `layers + 1` affine maps with ReLU after each but the
//! last. Weights are stored row-major `[out, in]` (the layout of candle's and PyTorch's
//! `Linear`), so each output is one contiguous dot product. The forward pass is written
//! for single samples (the control net runs once per step): no allocation, no framework
//! dispatch; docs/DECISIONS.md explains why this and not candle serves inference.

/// Shape of an MLP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Architecture {
    /// Input values per sample.
    pub inputs: usize,
    /// Output values per sample.
    pub outputs: usize,
    /// Hidden layers (≥ 1).
    pub layers: usize,
    /// Units per hidden layer (≥ 1).
    pub width: usize,
}

impl Architecture {
    /// `[out, in]` of each of the `layers + 1` affine maps, input side first.
    pub fn weight_shapes(&self) -> Vec<[usize; 2]> {
        (0..=self.layers)
            .map(|i| {
                let fan_in = if i == 0 { self.inputs } else { self.width };
                let fan_out = if i == self.layers { self.outputs } else { self.width };
                [fan_out, fan_in]
            })
            .collect()
    }

    /// Weights and biases in all.
    pub fn parameter_count(&self) -> usize {
        self.weight_shapes().iter().map(|[o, i]| o * i + o).sum()
    }

    /// Why this shape cannot be built, if it cannot.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [
            ("inputs", self.inputs),
            ("outputs", self.outputs),
            ("layers", self.layers),
            ("width", self.width),
        ] {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        Ok(())
    }
}

impl std::fmt::Display for Architecture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}×{} ({} → {})", self.layers, self.width, self.inputs, self.outputs)
    }
}

/// One affine map `y = W x + b`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Row-major `[out, in]`.
    pub weight: Vec<f32>,
    /// `[out]`.
    pub bias: Vec<f32>,
    pub inputs: usize,
    pub outputs: usize,
}

impl Dense {
    /// `y = W x + b` (then ReLU if `relu`) on `rows` samples stored row after row in `x`
    /// (`[rows, in]`) into `y` (`[rows, out]`). Each weight row is used for all samples while
    /// it is in cache; each sample's sums are [`dot`]'s, so a block gives the bits of its rows
    /// one by one.
    #[inline(always)]
    fn apply_rows(&self, x: &[f32], y: &mut [f32], rows: usize, relu: bool) {
        for (o, (row, &b)) in self.weight.chunks_exact(self.inputs).zip(&self.bias).enumerate() {
            for s in 0..rows {
                let v = dot(row, &x[s * self.inputs..(s + 1) * self.inputs]) + b;
                y[s * self.outputs + o] = if relu { v.max(0.0) } else { v };
            }
        }
    }
}

/// The layers of an MLP, acting on standardised values.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    arch: Architecture,
    dense: Vec<Dense>,
}

/// Scratch buffers for [`Mlp::forward`]; make one per thread and reuse it.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    a: Vec<f32>,
    b: Vec<f32>,
}

impl Workspace {
    pub fn new(arch: &Architecture) -> Self {
        let n = arch.width.max(arch.inputs).max(arch.outputs);
        Workspace { a: vec![0.0; n], b: vec![0.0; n] }
    }

    fn fit(&mut self, arch: &Architecture) {
        let n = arch.width.max(arch.inputs).max(arch.outputs);
        if self.a.len() < n {
            *self = Workspace::new(arch);
        }
    }
}

impl Mlp {
    /// From layers whose shapes the caller has checked against `arch`
    /// ([`Architecture::weight_shapes`]).
    pub(crate) fn from_dense(arch: Architecture, dense: Vec<Dense>) -> Self {
        debug_assert_eq!(dense.len(), arch.layers + 1);
        Mlp { arch, dense }
    }

    pub fn architecture(&self) -> &Architecture {
        &self.arch
    }

    /// The affine maps, input side first.
    pub fn dense(&self) -> &[Dense] {
        &self.dense
    }

    /// Forward pass of one standardised sample: `x` has `inputs` values, `y` gets
    /// `outputs` values. Allocates nothing once `ws` has grown to this network.
    ///
    /// # Panics
    /// If `x` or `y` has the wrong length.
    pub fn forward(&self, x: &[f32], y: &mut [f32], ws: &mut Workspace) {
        assert_eq!(x.len(), self.arch.inputs, "network input length");
        ws.fit(&self.arch);
        ws.a[..x.len()].copy_from_slice(x);
        self.forward_from_workspace(y, ws);
    }

    /// The input buffer of `ws` (length `inputs`), for callers that standardise into it
    /// before [`Mlp::forward_from_workspace`].
    pub(crate) fn input_buffer<'w>(&self, ws: &'w mut Workspace) -> &'w mut [f32] {
        ws.fit(&self.arch);
        &mut ws.a[..self.arch.inputs]
    }

    /// Input buffer for a block of `rows` samples (`[rows, inputs]`), for
    /// [`Mlp::forward_block`].
    pub(crate) fn block_input<'w>(&self, ws: &'w mut Workspace, rows: usize) -> &'w mut [f32] {
        let n = rows * self.arch.width.max(self.arch.inputs).max(self.arch.outputs);
        if ws.a.len() < n {
            ws.a.resize(n, 0.0);
            ws.b.resize(n, 0.0);
        }
        &mut ws.a[..rows * self.arch.inputs]
    }

    /// Forward pass of the `rows` samples in `ws`'s block input buffer into `y`
    /// (`[rows, outputs]`); equal bit for bit to `rows` single-sample passes.
    pub(crate) fn forward_block(&self, y: &mut [f32], rows: usize, ws: &mut Workspace) {
        assert_eq!(y.len(), rows * self.arch.outputs, "network output length");
        struct Op<'a> {
            mlp: &'a Mlp,
            y: &'a mut [f32],
            rows: usize,
            ws: &'a mut Workspace,
        }
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                self.mlp.forward_block_kernel(self.y, self.rows, self.ws);
            }
        }
        pulp::Arch::new().dispatch(Op { mlp: self, y, rows, ws });
    }

    /// [`Self::forward_block`]'s arithmetic, inlined into the function `pulp` compiled for
    /// the machine's SIMD level (wider registers for the same per-lane operations: no
    /// fused multiply-adds, so the same bits on every level).
    #[inline(always)]
    fn forward_block_kernel(&self, y: &mut [f32], rows: usize, ws: &mut Workspace) {
        let last = self.dense.len() - 1;
        let (mut cur, mut next) = (&mut ws.a, &mut ws.b);
        let mut n = self.arch.inputs;
        for (i, d) in self.dense.iter().enumerate() {
            if i == last {
                d.apply_rows(&cur[..rows * n], y, rows, false);
            } else {
                d.apply_rows(&cur[..rows * n], &mut next[..rows * d.outputs], rows, true);
                n = d.outputs;
                std::mem::swap(&mut cur, &mut next);
            }
        }
    }

    /// Forward pass of the sample already in `ws`'s input buffer: [`Self::forward_block`]
    /// of one row (its input buffer is the single sample's).
    pub(crate) fn forward_from_workspace(&self, y: &mut [f32], ws: &mut Workspace) {
        assert_eq!(y.len(), self.arch.outputs, "network output length");
        self.forward_block(y, 1, ws);
    }
}

/// Dot product with eight independent partial sums, so the compiler can keep them in
/// SIMD registers (a single running sum would pin it to one scalar chain).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}
