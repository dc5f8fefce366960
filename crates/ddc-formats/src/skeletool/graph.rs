//! `.graph` files: the embedded graph of a template (paper Sec. 3.3), written by
//! `ddc character build` and named by a `.character`'s `graph` keyword.
//!
//! ```text
//! ddc embedded graph file v1.0
//! nodes 3
//! 12.5 901 -3.25 17        ← x y z in millimetres, then the template vertex the node sits on
//! …
//! edges 2
//! 0 1                      ← node indices k < l
//! …
//! ```
//!
//! Positions are millimetres like every Skeletool file and metres once read. Edges are kept
//! as given (normalised to k < l, sorted, without repeats).

use super::{fmt_f32, write_lines};
use crate::text::{m_to_mm, LineReader};
use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError, Location};
use glam::Vec3;
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str = "ddc embedded graph file v1.0";

/// Most nodes a graph file may hold (the paper's graphs have ~500).
pub const MAX_GRAPH_NODES: usize = 1 << 20;

/// An embedded graph as stored: nodes on template vertices and their edges.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GraphFile {
    /// Node rest positions g_k, metres: `[K]`.
    pub positions: Vec<Vec3>,
    /// The template vertex each node sits on: `[K]`.
    pub node_vertex: Vec<u32>,
    /// Undirected edges `(k, l)`, k < l, sorted, unique: `[E]`.
    pub edges: Vec<(u32, u32)>,
}

/// Reads a `.graph` file. Errors: [`ErrorKind::BadHeader`]; [`ErrorKind::Syntax`] /
/// [`ErrorKind::NonFinite`] for a bad number; [`ErrorKind::CountMismatch`] for a line of the
/// wrong length or fewer lines than a count says; [`ErrorKind::IndexOutOfRange`] for an edge
/// naming a node ≥ K or a node to itself; [`ErrorKind::InvalidValue`] for more than
/// [`MAX_GRAPH_NODES`] nodes, or more edges than K(K−1)/2.
pub fn read_graph(path: &Path) -> Result<GraphFile> {
    let text = crate::text::read_text(path)?;
    let mut r = LineReader::new(path, &text);
    r.expect_header(HEADER)?;
    let count = |r: &mut LineReader<'_>, key: &str| -> Result<usize> {
        let l = r.expect_line(key)?;
        l.expect_len(2, key)?;
        l.expect_keyword(0, key, key)?;
        l.usize(1, key)
    };
    let k = count(&mut r, "nodes")?;
    if k > MAX_GRAPH_NODES {
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            Location::File,
            "nodes",
            format!("{k} nodes (at most {MAX_GRAPH_NODES})"),
        ));
    }
    let mut g = GraphFile {
        positions: Vec::with_capacity(k),
        node_vertex: Vec::with_capacity(k),
        edges: Vec::new(),
    };
    for _ in 0..k {
        let l = r.expect_line("node")?;
        l.expect_len(4, "node")?;
        g.positions
            .push(Vec3::new(l.mm(0, "x")?, l.mm(1, "y")?, l.mm(2, "z")?));
        let v = l.usize(3, "vertex")?;
        let v = u32::try_from(v)
            .map_err(|_| l.error(ErrorKind::InvalidValue, "vertex", "beyond u32"))?;
        g.node_vertex.push(v);
    }
    let e = count(&mut r, "edges")?;
    if e as u128 > (k as u128 * (k as u128).saturating_sub(1)) / 2 {
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            Location::File,
            "edges",
            format!("{e} edges for {k} nodes"),
        ));
    }
    for _ in 0..e {
        let l = r.expect_line("edge")?;
        l.expect_len(2, "edge")?;
        let (a, b) = (l.usize(0, "edge")?, l.usize(1, "edge")?);
        if a >= k || b >= k || a == b {
            return Err(l.error(
                ErrorKind::IndexOutOfRange,
                "edge",
                format!("edge {a}–{b} of a graph of {k} nodes"),
            ));
        }
        g.edges.push((a.min(b) as u32, a.max(b) as u32));
    }
    if let Some(l) = r.next_line() {
        return Err(l.error(
            ErrorKind::CountMismatch,
            "edges",
            format!("more lines than the {e} edges announced"),
        ));
    }
    g.edges.sort_unstable();
    g.edges.dedup();
    Ok(g)
}

/// Writes `graph` (millimetres). [`ErrorKind::CountMismatch`] when `positions` and
/// `node_vertex` differ in length, [`ErrorKind::IndexOutOfRange`] for an edge naming a node
/// ≥ K.
pub fn write_graph(path: &Path, graph: &GraphFile) -> Result<()> {
    let k = graph.positions.len();
    let bad = |kind, field: &str, message: String| {
        InputError::new(kind, path, Location::File, field, message)
    };
    if graph.node_vertex.len() != k {
        let msg = format!(
            "{k} node positions, {} node vertices",
            graph.node_vertex.len()
        );
        return Err(bad(ErrorKind::CountMismatch, "nodes", msg));
    }
    if let Some((a, b)) = graph
        .edges
        .iter()
        .find(|(a, b)| *a as usize >= k || *b as usize >= k || a == b)
    {
        let msg = format!("edge {a}–{b} of a graph of {k} nodes");
        return Err(bad(ErrorKind::IndexOutOfRange, "edge", msg));
    }
    let mut s = String::with_capacity(32 * k + 12 * graph.edges.len() + 64);
    let _ = writeln!(s, "{HEADER}\nnodes {k}");
    for (p, v) in graph.positions.iter().zip(&graph.node_vertex) {
        let mm = |x: f32| fmt_f32(m_to_mm(x));
        let _ = writeln!(s, "{} {} {} {v}", mm(p.x), mm(p.y), mm(p.z));
    }
    let _ = writeln!(s, "edges {}", graph.edges.len());
    for (a, b) in &graph.edges {
        let _ = writeln!(s, "{} {}", a.min(b), a.max(b));
    }
    write_lines(path, &s)
}
