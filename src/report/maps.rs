//! Coverage maps at a few heights (`cellc report`): one horizontal layer
//! of cells, each coloured by how its weight in J splits into clear,
//! shadowed, unobserved and in no view, the same split `cellc eval`'s
//! coverage figures sum over the whole cell (docs/eval.md).

use crate::lower::Grid;
use crate::prob::CellFields;
use serde::Serialize;

/// The heights shown: the layers below which these shares of the weight
/// lie.
const QUANTILES: [f64; 3] = [0.25, 0.5, 0.75];
/// A map's longer side, pixels (each cell a square of whole pixels).
const MAP_PX: usize = 320;

/// One layer's figures: its height, its share of the weight, and how its
/// weight splits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoverageLayer {
    /// The layer's index (z) and its cells' centre height, metres.
    pub layer: usize,
    pub z_m: f64,
    /// The share of J's weight in this layer.
    pub weight_share: f64,
    /// Shares of the layer's weight (summing to 1).
    pub clear: f64,
    pub shadowed: f64,
    pub unobserved: f64,
    pub unviewed: f64,
}

/// What the maps are drawn from: the fused fields, each sensor's view
/// fractions and each cell's weight in J (`Evaluator::cell_weights`).
pub struct MapInputs<'a> {
    pub grid: &'a Grid,
    pub fields: &'a CellFields,
    pub views: &'a [Vec<f32>],
    pub weights: &'a [f64],
}

impl MapInputs<'_> {
    /// A cell's weight split [clear, shadowed, unobserved, in no view],
    /// as the cost's coverage sums split it (they add up to 1).
    pub fn shares(&self, cell: usize) -> [f64; 4] {
        let unviewed: f64 = self
            .views
            .iter()
            .map(|v| 1.0 - f64::from(v[cell]))
            .product();
        if unviewed >= 1.0 {
            return [0.0, 0.0, 0.0, 1.0];
        }
        let (ga, vda) = (self.fields.p_ga[cell], self.fields.p_vda[cell]);
        [
            (1.0 - ga) * (1.0 - vda),
            ga - unviewed,
            (1.0 - ga) * vda,
            unviewed,
        ]
    }

    /// Layer `z`'s figures (`None` when it holds no weight).
    pub fn layer(&self, z: usize) -> Option<CoverageLayer> {
        let [nx, ny, _] = self.grid.dims;
        let total: f64 = self.weights.iter().sum();
        let mut sums = [0.0; 4];
        let mut weight = 0.0;
        for cell in z * nx * ny..(z + 1) * nx * ny {
            let w = self.weights[cell];
            if w > 0.0 {
                let shares = self.shares(cell);
                for (sum, share) in sums.iter_mut().zip(shares) {
                    *sum += w * share;
                }
                weight += w;
            }
        }
        (weight > 0.0).then(|| CoverageLayer {
            layer: z,
            z_m: self.grid.centre(z * nx * ny)[2],
            weight_share: weight / total,
            clear: sums[0] / weight,
            shadowed: sums[1] / weight,
            unobserved: sums[2] / weight,
            unviewed: sums[3] / weight,
        })
    }

    /// The layers at the weight's quartiles of height (distinct, rising).
    pub fn layers(&self) -> Vec<CoverageLayer> {
        let [nx, ny, nz] = self.grid.dims;
        let per_layer: Vec<f64> = (0..nz)
            .map(|z| self.weights[z * nx * ny..(z + 1) * nx * ny].iter().sum())
            .collect();
        let total: f64 = per_layer.iter().sum();
        if total <= 0.0 {
            return Vec::new();
        }
        let mut chosen: Vec<usize> = Vec::new();
        for q in QUANTILES {
            let mut below = 0.0;
            let z = per_layer
                .iter()
                .position(|w| {
                    below += w;
                    below >= q * total
                })
                .unwrap_or(nz - 1);
            if chosen.last() != Some(&z) {
                chosen.push(z);
            }
        }
        chosen.into_iter().filter_map(|z| self.layer(z)).collect()
    }

    /// Layer `z` as a PNG, seen from above (x to the right, y up): each
    /// cell's colour mixes green (clear), orange (shadowed), purple
    /// (unobserved) and grey (in no view) by its shares, paler where it
    /// weighs less; white where J does not weigh it.
    pub fn png(&self, z: usize) -> Vec<u8> {
        let [nx, ny, _] = self.grid.dims;
        let scale = (MAP_PX / nx.max(ny)).clamp(1, 16);
        let (w_px, h_px) = (nx * scale, ny * scale);
        let base = z * nx * ny;
        let top = self.weights[base..base + nx * ny]
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let colours = [
            [46.0, 160.0, 67.0],
            [240.0, 140.0, 20.0],
            [142.0, 69.0, 173.0],
            [90.0, 90.0, 90.0],
        ];
        let mut rgb = vec![255u8; w_px * h_px * 3];
        for iy in 0..ny {
            for ix in 0..nx {
                let cell = base + ix + nx * iy;
                let w = self.weights[cell];
                if w <= 0.0 || top <= 0.0 {
                    continue;
                }
                let shares = self.shares(cell);
                let strength = 0.3 + 0.7 * (w / top).sqrt();
                let pixel: [u8; 3] = std::array::from_fn(|c| {
                    let mixed: f64 = shares.iter().zip(&colours).map(|(s, k)| s * k[c]).sum();
                    (255.0 + strength * (mixed - 255.0))
                        .round()
                        .clamp(0.0, 255.0) as u8
                });
                // Image rows run down: y up is row ny - 1 - iy.
                for py in 0..scale {
                    let row = (ny - 1 - iy) * scale + py;
                    for px in 0..scale {
                        let at = 3 * (row * w_px + ix * scale + px);
                        rgb[at..at + 3].copy_from_slice(&pixel);
                    }
                }
            }
        }
        encode_png(&rgb, w_px as u32, h_px as u32)
    }
}

/// An RGB image as PNG bytes.
fn encode_png(rgb: &[u8], width: u32, height: u32) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // Writing to memory cannot fail but for a wrong length, which
        // `png` checks; an empty image is then left out of the page.
        let written = encoder.write_header().and_then(|mut w| {
            w.write_image_data(rgb)?;
            w.finish()
        });
        if written.is_err() {
            return Vec::new();
        }
    }
    out
}
