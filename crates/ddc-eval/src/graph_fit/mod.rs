//! `graph-fit`: the embedded graph's parameters (A, T) fitted by least squares to one
//! ground-truth mesh — the best the coarse character of Eq. 4 (`eq:coarseCharacter`: Eq. 2,
//! `eq:vnr`, with D = 0, then Eq. 3, `eq:vi`) can represent a frame.
//!
//! Per frame, with the frame's DOFs θ and the ground-truth vertices x_i `[N]`:
//!
//! 1. **Undo the skinning.** Eq. 3 (`eq:vi`) moves each canonical vertex by its own blended
//!    transform (R_sk,i, t_sk,i) (rigid for DQS), so the canonical-space targets are
//!    y_i = R_sk,i⁻¹ (x_i − t_sk,i), and a canonical error is the same posed error.
//! 2. **Fit Eq. 2 (`eq:vnr`) to y** by minimising E(A, T) =
//!    `Σ_i ‖Σ_k w_ik (R_k (v̂_i − g_k) + g_k + t_k) − y_i‖²` plus
//!    `λ Σ_(k→l) ‖R_k (g_l − g_k) + g_k + t_k − (g_l + t_l)‖²`,
//!    the second sum a small as-rigid-as-possible term over the graph's edges (both
//!    directions) that only decides what the data leave open (λ = `regularisation` · N / 2E).
//!    Start: each node's weighted Procrustes fit of its vertices (rotation by the iteration of
//!    Müller et al. 2016, translation from the weighted centroids). Then Levenberg–Marquardt
//!    steps on all nodes together: rotations updated as R_k ← exp([ω_k]×) R_k, the normal
//!    equations block-sparse (a 6×6 block per pair of nodes sharing a vertex or an edge),
//!    solved inexactly by preconditioned conjugate gradients (rotations: each node's 3×3
//!    block; translations: their frame-independent block, factored once); a step that does
//!    not lower E is retried with more damping. It stops after a step that lowers E by less
//!    than `tolerance` (1 %: on the tiny capture the mean RMS of 20 frames was 1.110 mm
//!    against 1.108 mm run to convergence, in a tenth of the time), or below 1 µm RMS.
//! 3. **Euler angles** a_k with R_k = Rz·Ry·Rx (the repository's convention,
//!    [`ddc_character::euler_to_matrix`]) and T; [`GraphFitter::pose`] re-poses them through
//!    `Character::pose_into`, the code the runtime poses EGNet's output with.
//!
//! All in f64 and single-threaded per frame (callers fit frames in parallel).

mod system;

use crate::error::EvalError;
use ddc_character::skinning::skin_transforms;
use ddc_character::{embedded_deformation, Character, Deformation, Skinning};
use ddc_core::glam::{DMat3, DQuat, DVec3, Vec3};
use system::{NodeJacobian, Pattern, System, TranslationFactor};

/// How a frame is fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraphFitOptions {
    /// Levenberg–Marquardt steps at most.
    pub iterations: usize,
    /// Weight of the graph's as-rigid-as-possible term against the data term, per residual
    /// (λ = this · N / 2E).
    pub regularisation: f64,
    /// Conjugate-gradient iterations at most per step.
    pub cg_iterations: usize,
    /// A step's conjugate gradients stop when the residual is below this fraction of the
    /// gradient's norm (an inexact Gauss–Newton step).
    pub cg_tolerance: f64,
    /// Stop when a step lowers E by less than this fraction.
    pub tolerance: f64,
    /// The skinning of Eq. 3 (`eq:vi`) that is undone (the runtime's: DQS).
    pub skinning: Skinning,
}

impl Default for GraphFitOptions {
    fn default() -> Self {
        GraphFitOptions {
            iterations: 10,
            regularisation: 1e-5,
            cg_iterations: 300,
            cg_tolerance: 1e-3,
            tolerance: 1e-2,
            skinning: Skinning::Dqs,
        }
    }
}

/// The fitted graph parameters of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphFit {
    /// A: Euler angles a_k (R = Rz·Ry·Rx), `[K]`.
    pub rotations: Vec<Vec3>,
    /// T: translations t_k, metres, `[K]`.
    pub translations: Vec<Vec3>,
    /// √(data term / N): the root-mean-square distance of the fitted canonical vertices to
    /// the targets, metres.
    pub rms_m: f64,
    /// Levenberg–Marquardt steps taken.
    pub iterations: usize,
    /// Conjugate-gradient iterations taken over all steps.
    pub cg_iterations: usize,
}

impl GraphFit {
    /// The fit as a deformation of Eq. 2 (`eq:vnr`), D = 0.
    pub fn deformation(&self) -> Deformation<'_> {
        Deformation {
            rotations: &self.rotations,
            translations: &self.translations,
            displacements: &[],
        }
    }
}

/// A character's constants for fitting its embedded graph to meshes.
#[derive(Debug, Clone)]
pub struct GraphFitter {
    character: Character,
    options: GraphFitOptions,
    /// g_k `[K]`.
    nodes: Vec<DVec3>,
    /// Vertex rows of the entries (vertex i, node k) `[N+1]`.
    rows: Vec<u32>,
    /// i of each entry `[nnz]`.
    entry_vertex: Vec<u32>,
    /// k of each entry `[nnz]`.
    entry_node: Vec<u32>,
    /// w_ik of each entry `[nnz]`.
    entry_weight: Vec<f64>,
    /// v̂_i − g_k of each entry `[nnz]`.
    entry_offset: Vec<DVec3>,
    /// Entries of each node: `node_rows [K+1]` into `node_entries [nnz]`.
    node_rows: Vec<u32>,
    node_entries: Vec<u32>,
    /// The graph's undirected edges `[E]`.
    edges: Vec<(u32, u32)>,
    /// λ per directed edge residual.
    lambda: f64,
    pattern: Pattern,
    /// The factored translation block of the normal equations (the preconditioner's).
    translations: TranslationFactor,
}

/// [v]×: the matrix with [v]× w = v × w.
fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// Euler angles (x, y, z) with R = Rz(z)·Ry(y)·Rx(x); y ∈ [−π/2, π/2].
pub fn euler_from_matrix(m: DMat3) -> DVec3 {
    // Row r, column c is m.col(c)[r]: R20 = −sin y, R21 = cos y sin x, R22 = cos y cos x,
    // R10 = cos y sin z, R00 = cos y cos z.
    let r20 = m.x_axis.z.clamp(-1.0, 1.0);
    let y = (-r20).asin();
    if r20.abs() < 1.0 - 1e-12 {
        let x = m.y_axis.z.atan2(m.z_axis.z);
        let z = m.x_axis.y.atan2(m.x_axis.x);
        DVec3::new(x, y, z)
    } else {
        // Gimbal lock: only x ∓ z is determined; take x = 0 (R01 = −sin z, R11 = cos z).
        DVec3::new(0.0, y, (-m.y_axis.x).atan2(m.y_axis.y))
    }
}

/// The rotation R maximising tr(Rᵀ A) (the rotation of A's polar decomposition), by the
/// iteration of Müller et al. 2016 ("A robust method to extract the rotational part of
/// deformations") from the identity.
fn rotation_of(a: DMat3) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for _ in 0..100 {
        let r = DMat3::from_quat(q);
        let num = r.x_axis.cross(a.x_axis) + r.y_axis.cross(a.y_axis) + r.z_axis.cross(a.z_axis);
        let den = (r.x_axis.dot(a.x_axis) + r.y_axis.dot(a.y_axis) + r.z_axis.dot(a.z_axis)).abs()
            + 1e-12;
        let w = num / den;
        let angle = w.length();
        if angle < 1e-12 || !angle.is_finite() {
            break;
        }
        q = (DQuat::from_axis_angle(w / angle, angle) * q).normalize();
    }
    q
}

impl GraphFitter {
    /// The constants of `character`'s template and embedded graph.
    pub fn new(character: &Character, options: GraphFitOptions) -> Result<GraphFitter, EvalError> {
        let graph = &character.graph;
        graph.validate()?;
        let (n, k) = (character.vertex_count(), graph.node_count());
        if graph.weights.len() != n {
            return Err(EvalError::Invalid(format!(
                "graph fit: the graph weighs {} vertices, the template has {n}",
                graph.weights.len()
            )));
        }
        let nodes: Vec<DVec3> = graph.positions.iter().map(|p| p.as_dvec3()).collect();
        let mut rows = vec![0u32];
        let (mut entry_vertex, mut entry_node) = (vec![], vec![]);
        let (mut entry_weight, mut entry_offset) = (vec![], vec![]);
        let mut per_node: Vec<Vec<u32>> = vec![Vec::new(); k];
        let mut pairs = Vec::new();
        for (i, v) in character.mesh.positions.iter().enumerate() {
            let (ks, ws) = graph.weights.row(i);
            for (a, (&kk, &w)) in ks.iter().zip(ws).enumerate() {
                per_node[kk as usize].push(entry_node.len() as u32);
                entry_vertex.push(i as u32);
                entry_node.push(kk);
                entry_weight.push(w as f64);
                entry_offset.push(v.as_dvec3() - nodes[kk as usize]);
                pairs.extend(ks[a + 1..].iter().map(|&l| (kk, l)));
            }
            rows.push(entry_node.len() as u32);
        }
        let mut node_rows = vec![0u32];
        let mut node_entries = Vec::with_capacity(entry_node.len());
        for list in &per_node {
            node_entries.extend_from_slice(list);
            node_rows.push(node_entries.len() as u32);
        }
        let edges = graph.edges.clone();
        let lambda = if edges.is_empty() {
            0.0
        } else {
            options.regularisation.max(0.0) * n as f64 / (2 * edges.len()) as f64
        };
        let pattern = Pattern::new(k, pairs.into_iter().chain(edges.iter().copied()));
        // H_ττ = (Wᵀ W + λ Σ_(k→l) (e_k − e_l)(e_k − e_l)ᵀ) ⊗ I₃, whatever the frame.
        let mut m = vec![0.0f64; k * k];
        for i in 0..n {
            let r = rows[i] as usize..rows[i + 1] as usize;
            for a in r.clone() {
                for b in r.clone() {
                    let (ka, kb) = (entry_node[a] as usize, entry_node[b] as usize);
                    m[ka * k + kb] += entry_weight[a] * entry_weight[b];
                }
            }
        }
        for &(a, b) in &edges {
            let (a, b) = (a as usize, b as usize);
            // Both directions of the edge.
            m[a * k + a] += 2.0 * lambda;
            m[b * k + b] += 2.0 * lambda;
            m[a * k + b] -= 2.0 * lambda;
            m[b * k + a] -= 2.0 * lambda;
        }
        let mean = (0..k).map(|i| m[i * k + i]).sum::<f64>() / k.max(1) as f64;
        (0..k).for_each(|i| m[i * k + i] += 1e-9 * mean + 1e-300);
        let translations = TranslationFactor::new(m, k);
        Ok(GraphFitter {
            character: character.clone(),
            options,
            nodes,
            rows,
            entry_vertex,
            entry_node,
            entry_weight,
            entry_offset,
            node_rows,
            node_entries,
            edges,
            lambda,
            pattern,
            translations,
        })
    }

    /// The character fitted to.
    pub fn character(&self) -> &Character {
        &self.character
    }

    /// The options.
    pub fn options(&self) -> &GraphFitOptions {
        &self.options
    }

    /// The canonical-space targets y `[N]` of a posed mesh `posed: [N]` at DOFs `dofs: [≤ D]`:
    /// each vertex moved back by the inverse of its own skinning transform.
    pub fn canonical_targets(&self, dofs: &[f32], posed: &[Vec3]) -> Result<Vec<DVec3>, EvalError> {
        let c = &self.character;
        if posed.len() != c.vertex_count() {
            return Err(EvalError::VertexCount {
                truth: posed.len(),
                predicted: c.vertex_count(),
            });
        }
        if let Some(i) = posed.iter().position(|p| !p.is_finite()) {
            return Err(EvalError::Invalid(format!(
                "graph fit: target vertex {i} is not finite ({})",
                posed[i]
            )));
        }
        let pose = c.skinning_pose(dofs)?;
        let transforms = skin_transforms(&c.skin_weights, &pose, self.options.skinning)?;
        Ok(transforms
            .iter()
            .zip(posed)
            .map(|(x, p)| {
                let m = ddc_core::glam::Mat3::from(x.matrix3).as_dmat3();
                let t = Vec3::from(x.translation).as_dvec3();
                m.inverse() * (p.as_dvec3() - t)
            })
            .collect())
    }

    /// The graph parameters that best pose the template onto `posed: [N]` at `dofs: [≤ D]`.
    pub fn fit(&self, dofs: &[f32], posed: &[Vec3]) -> Result<GraphFit, EvalError> {
        let targets = self.canonical_targets(dofs, posed)?;
        Ok(self.fit_canonical(&targets))
    }

    /// The fit as posed vertices `[N]` at `dofs`, through `Character::pose_into` (the runtime's
    /// posing of EGNet's output).
    pub fn pose(&self, dofs: &[f32], fit: &GraphFit) -> Result<Vec<Vec3>, EvalError> {
        Ok(self.character.pose_deformed(
            dofs,
            Vec3::ZERO,
            &fit.deformation(),
            self.options.skinning,
        )?)
    }

    /// The fit's deformed canonical vertices y `[N]` (Eq. 2, `eq:vnr`, D = 0).
    pub fn canonical(&self, fit: &GraphFit) -> Result<Vec<Vec3>, EvalError> {
        let c = &self.character;
        Ok(embedded_deformation(
            &c.mesh.positions,
            &c.graph,
            &fit.deformation(),
        )?)
    }

    /// The graph parameters whose deformed template (Eq. 2, `eq:vnr`) best matches the
    /// canonical targets `targets: [N]` (see the module docs).
    pub fn fit_canonical(&self, targets: &[DVec3]) -> GraphFit {
        let o = &self.options;
        let (mut rot, mut t) = self.initial(targets);
        let mut mats: Vec<DMat3> = rot.iter().map(|q| DMat3::from_quat(*q)).collect();
        let (mut data, mut reg) = self.energy(targets, &mats, &t);
        let mut mu = 1e-4;
        let mut system = System::new(&self.pattern);
        let (mut steps, mut cg) = (0, 0);
        // Done below 1 µm RMS (a frame the skinned template already is).
        let done_below = 1e-12 * targets.len() as f64;
        while steps < o.iterations && data + reg > done_below {
            steps += 1;
            self.assemble(targets, &mats, &t, &mut system);
            let diag = system.diagonal(&self.pattern);
            let floor = 1e-9 * diag.iter().sum::<f64>() / diag.len().max(1) as f64 + 1e-300;
            let mut accepted = None;
            for _ in 0..10 {
                let damping: Vec<f64> = diag.iter().map(|d| mu * d + floor).collect();
                let (delta, taken) = system.solve(
                    &self.pattern,
                    &damping,
                    &self.translations,
                    o.cg_iterations,
                    o.cg_tolerance,
                );
                cg += taken;
                let (r2, t2) = step(&rot, &t, &delta);
                let m2: Vec<DMat3> = r2.iter().map(|q| DMat3::from_quat(*q)).collect();
                let (d2, g2) = self.energy(targets, &m2, &t2);
                if d2 + g2 < data + reg {
                    accepted = Some((r2, m2, t2, d2, g2));
                    mu = (mu / 3.0).max(1e-12);
                    break;
                }
                mu *= 10.0;
            }
            let Some((r2, m2, t2, d2, g2)) = accepted else {
                break;
            };
            let decrease = (data + reg - d2 - g2) / (data + reg);
            (rot, mats, t, data, reg) = (r2, m2, t2, d2, g2);
            if decrease < o.tolerance {
                break;
            }
        }
        let n = targets.len().max(1) as f64;
        GraphFit {
            rotations: mats
                .iter()
                .map(|m| euler_from_matrix(*m).as_vec3())
                .collect(),
            translations: t.iter().map(|x| x.as_vec3()).collect(),
            rms_m: (data / n).sqrt(),
            iterations: steps,
            cg_iterations: cg,
        }
    }

    /// Each node's weighted Procrustes fit of its vertices: rotation and translation `[K]`
    /// (identity where a node weighs no vertex).
    fn initial(&self, y: &[DVec3]) -> (Vec<DQuat>, Vec<DVec3>) {
        let k = self.nodes.len();
        let mut rot = vec![DQuat::IDENTITY; k];
        let mut t = vec![DVec3::ZERO; k];
        for node in 0..k {
            let entries = &self.node_entries
                [self.node_rows[node] as usize..self.node_rows[node + 1] as usize];
            let (mut sw, mut cv, mut cy) = (0.0, DVec3::ZERO, DVec3::ZERO);
            for &e in entries {
                let (w, i) = (
                    self.entry_weight[e as usize],
                    self.entry_vertex[e as usize] as usize,
                );
                sw += w;
                cv += w * (self.entry_offset[e as usize] + self.nodes[node]);
                cy += w * y[i];
            }
            if sw <= 0.0 {
                continue;
            }
            let (cv, cy) = (cv / sw, cy / sw);
            let mut a = DMat3::ZERO;
            for &e in entries {
                let (w, i) = (
                    self.entry_weight[e as usize],
                    self.entry_vertex[e as usize] as usize,
                );
                let v = self.entry_offset[e as usize] + self.nodes[node] - cv;
                let d = y[i] - cy;
                // A = Σ w d vᵀ (column c is d · v_c).
                a += DMat3::from_cols(d * (w * v.x), d * (w * v.y), d * (w * v.z));
            }
            let q = rotation_of(a);
            rot[node] = q;
            let g = self.nodes[node];
            t[node] = cy - DMat3::from_quat(q) * (cv - g) - g;
        }
        (rot, t)
    }

    /// The data term and the λ-weighted graph term of E at rotations `m` and translations `t`.
    fn energy(&self, y: &[DVec3], m: &[DMat3], t: &[DVec3]) -> (f64, f64) {
        let mut data = 0.0;
        for (i, target) in y.iter().enumerate() {
            let r = self.vertex_prediction(i, m, t, |_, _, _| {}) - *target;
            data += r.length_squared();
        }
        let mut reg = 0.0;
        if self.lambda > 0.0 {
            for &(a, b) in &self.edges {
                for (k, l) in [(a, b), (b, a)] {
                    let (_, e) = self.edge_residual(k as usize, l as usize, m, t);
                    reg += self.lambda * e.length_squared();
                }
            }
        }
        (data, reg)
    }

    /// Σ_k w_ik (R_k (v̂_i − g_k) + g_k + t_k), calling `each(node, w, R_k (v̂_i − g_k))`.
    #[inline]
    fn vertex_prediction(
        &self,
        i: usize,
        m: &[DMat3],
        t: &[DVec3],
        mut each: impl FnMut(u32, f64, DVec3),
    ) -> DVec3 {
        let mut u = DVec3::ZERO;
        for e in self.rows[i] as usize..self.rows[i + 1] as usize {
            let (k, w) = (self.entry_node[e], self.entry_weight[e]);
            let q = m[k as usize] * self.entry_offset[e];
            each(k, w, q);
            u += w * (q + self.nodes[k as usize] + t[k as usize]);
        }
        u
    }

    /// R_k (g_l − g_k) and the edge residual R_k (g_l − g_k) + g_k + t_k − (g_l + t_l).
    #[inline]
    fn edge_residual(&self, k: usize, l: usize, m: &[DMat3], t: &[DVec3]) -> (DVec3, DVec3) {
        let d = self.nodes[l] - self.nodes[k];
        let s = m[k] * d;
        (s, s - d + t[k] - t[l])
    }

    /// The Gauss–Newton normal equations at (m, t) into `system`.
    fn assemble(&self, y: &[DVec3], m: &[DMat3], t: &[DVec3], system: &mut System) {
        system.clear();
        let mut jac: Vec<NodeJacobian> = Vec::with_capacity(16);
        for (i, target) in y.iter().enumerate() {
            jac.clear();
            let u = self.vertex_prediction(i, m, t, |node, w, q| {
                // ∂/∂ω of w R q̂ with R ← exp([ω]×) R: −w [R q̂]×; ∂/∂τ: w I.
                jac.push(NodeJacobian {
                    node,
                    p: skew(q) * -w,
                    q: DMat3::IDENTITY * w,
                });
            });
            system.add(&self.pattern, &jac, u - *target);
        }
        if self.lambda > 0.0 {
            let s = self.lambda.sqrt();
            for &(a, b) in &self.edges {
                for (k, l) in [(a, b), (b, a)] {
                    let (rot, e) = self.edge_residual(k as usize, l as usize, m, t);
                    let jac = [
                        NodeJacobian {
                            node: k,
                            p: skew(rot) * -s,
                            q: DMat3::IDENTITY * s,
                        },
                        NodeJacobian {
                            node: l,
                            p: DMat3::ZERO,
                            q: DMat3::IDENTITY * -s,
                        },
                    ];
                    system.add(&self.pattern, &jac, e * s);
                }
            }
        }
    }
}

/// Rotations and translations after the step `delta: [6K]` (ω then τ per node).
fn step(rot: &[DQuat], t: &[DVec3], delta: &[f64]) -> (Vec<DQuat>, Vec<DVec3>) {
    let mut r2 = Vec::with_capacity(rot.len());
    let mut t2 = Vec::with_capacity(t.len());
    for (k, (q, x)) in rot.iter().zip(t).enumerate() {
        let d = &delta[6 * k..6 * k + 6];
        let w = DVec3::new(d[0], d[1], d[2]);
        r2.push((DQuat::from_scaled_axis(w) * *q).normalize());
        t2.push(*x + DVec3::new(d[3], d[4], d[5]));
    }
    (r2, t2)
}

#[cfg(test)]
mod tests;
