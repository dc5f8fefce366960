//! Where the networks come from: [`NetSource`] (plain weights in memory or in a `.safetensors`
//! file), the adjacencies they convolve over, and their checked construction.

use std::path::Path;

use ddc_character::Character;
use ddc_sagc::{Isa, IsaLevel, PlainSagcn, Precision, SagcnWeights};

use crate::{Result, RuntimeError};

/// Where a network's weights come from: plain [`SagcnWeights`] (e.g. exported from a trained
/// burn module), in memory or in the `.safetensors` file [`SagcnWeights::save`] wrote. The
/// network's graph is rebuilt from the character (its R-ring neighbourhoods with the weights'
/// R); the weights' node count and feature sizes must fit it.
#[derive(Clone, Copy, Debug)]
pub enum NetSource<'a> {
    /// In-memory weights.
    Weights(&'a SagcnWeights),
    /// A `.safetensors` file written by [`SagcnWeights::save`].
    File(&'a Path),
}

/// Adjacency EGNet convolves over: the embedded graph's edges, `[K]` neighbour lists.
pub fn egnet_adjacency(character: &Character) -> Vec<Vec<u32>> {
    let a = &character.graph.neighbors;
    (0..a.len()).map(|k| a.neighbors(k).to_vec()).collect()
}

/// Adjacency DeltaNet convolves over: the template mesh's edges, `[N]` neighbour lists.
pub fn deltanet_adjacency(character: &Character) -> Result<Vec<Vec<u32>>> {
    let a = ddc_character::Adjacency::from_mesh(&character.mesh)?;
    Ok((0..a.len()).map(|i| a.neighbors(i).to_vec()).collect())
}

/// What a network must look like in the runtime: its name, node count and feature sizes.
pub(super) struct Expected {
    pub(super) net: &'static str,
    pub(super) nodes: (&'static str, usize),
    pub(super) input: (&'static str, usize),
    pub(super) output: usize,
}

/// The plain network of `src` over the ring graph of `adjacency`, after checking that the
/// weights fit `expected` (each mismatch an error naming the network and where its weights
/// came from).
pub(super) fn build(
    src: NetSource<'_>,
    expected: Expected,
    adjacency: impl FnOnce() -> Result<Vec<Vec<u32>>>,
    precision: Precision,
    isa: Option<IsaLevel>,
) -> Result<PlainSagcn> {
    let isa = match isa {
        None => None,
        Some(level) => Some(Isa::new(level).ok_or_else(|| {
            RuntimeError::Config(format!(
                "instruction set {level}: this CPU runs up to {}",
                Isa::detect()
            ))
        })?),
    };
    let loaded;
    let (weights, origin) = match src {
        NetSource::Weights(w) => (w, "in-memory weights".to_string()),
        NetSource::File(path) => {
            loaded = SagcnWeights::load(path)?;
            (&loaded, path.display().to_string())
        }
    };
    let fits = |what: &'static str, want: usize, got: usize| -> Result<()> {
        if want == got {
            return Ok(());
        }
        Err(RuntimeError::Mismatch {
            net: expected.net,
            origin: origin.clone(),
            what,
            expected: want,
            got,
        })
    };
    fits(expected.nodes.0, expected.nodes.1, weights.nodes)?;
    fits(expected.input.0, expected.input.1, weights.input)?;
    fits("output features", expected.output, weights.output)?;
    let net = PlainSagcn::from_adjacency(weights, &adjacency()?, precision)?;
    Ok(match isa {
        Some(isa) => net.with_isa(isa),
        None => net,
    })
}
