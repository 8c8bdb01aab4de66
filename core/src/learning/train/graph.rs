//! The MLP as a candle graph: the forward pass training differentiates, the validation
//! MSE, and [`CandleNetwork`], a trained network evaluated with candle.

use crate::learning::network::Network;
use candle_core::{Device, Module, Tensor};

/// The MLP on standardised rows `x` `[b, in]`; `params` alternate weight `[out, in]` and
/// bias `[out]`.
pub(super) fn forward(params: &[Tensor], x: &Tensor) -> candle_core::Result<Tensor> {
    let layers = params.len() / 2;
    let mut h = x.clone();
    for i in 0..layers {
        h = candle_nn::Linear::new(params[2 * i].clone(), Some(params[2 * i + 1].clone())).forward(&h)?;
        if i + 1 < layers {
            h = h.relu()?;
        }
    }
    Ok(h)
}

/// Mean squared error over all values of standardised rows, in chunks.
pub(super) fn mse(
    params: &[Tensor],
    x: &[f32],
    y: &[f32],
    ni: usize,
    no: usize,
    dev: &Device,
) -> candle_core::Result<f64> {
    const CHUNK: usize = 4096;
    let rows = x.len() / ni;
    let mut sum = 0.0f64;
    for start in (0..rows).step_by(CHUNK) {
        let r = CHUNK.min(rows - start);
        let xt = Tensor::from_slice(&x[start * ni..(start + r) * ni], (r, ni), dev)?;
        let yt = Tensor::from_slice(&y[start * no..(start + r) * no], (r, no), dev)?;
        let se = forward(params, &xt)?.sub(&yt)?.sqr()?.sum_all()?.to_scalar::<f32>()?;
        sum += f64::from(se);
    }
    Ok(sum / (rows * no) as f64)
}

/// The same network evaluated with candle: the reference the plain inference path is
/// tested against, and the other side of the latency benchmark.
#[derive(Debug)]
pub struct CandleNetwork {
    params: Vec<Tensor>,
    in_mean: Tensor,
    in_std: Tensor,
    out_mean: Tensor,
    out_std: Tensor,
    inputs: usize,
}

impl CandleNetwork {
    pub fn new(network: &Network) -> candle_core::Result<Self> {
        let dev = Device::Cpu;
        let mut params = Vec::new();
        for d in network.mlp().dense() {
            params.push(Tensor::from_slice(&d.weight, (d.outputs, d.inputs), &dev)?);
            params.push(Tensor::from_slice(&d.bias, d.outputs, &dev)?);
        }
        let t = |v: &[f32]| Tensor::from_slice(v, v.len(), &dev);
        Ok(CandleNetwork {
            params,
            in_mean: t(network.input_norm().mean())?,
            in_std: t(network.input_norm().std())?,
            out_mean: t(network.output_norm().mean())?,
            out_std: t(network.output_norm().std())?,
            inputs: network.inputs(),
        })
    }

    /// Predict rows of `inputs` (row-major `[n, inputs]`), in the data's units.
    pub fn predict(&self, inputs: &[f32]) -> candle_core::Result<Vec<f32>> {
        let x = Tensor::from_slice(inputs, (inputs.len() / self.inputs, self.inputs), &Device::Cpu)?;
        let z = x.broadcast_sub(&self.in_mean)?.broadcast_div(&self.in_std)?;
        let y = forward(&self.params, &z)?.broadcast_mul(&self.out_std)?.broadcast_add(&self.out_mean)?;
        y.flatten_all()?.to_vec1::<f32>()
    }
}
