//! Simplicial meshes: triangles in 2D, tetrahedra in 3D, stored flat.

use std::collections::HashMap;

use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};

/// A mesh of D-simplices. Connectivity is flat: element `e` has nodes
/// `elements[e * (D + 1) .. (e + 1) * (D + 1)]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimplexMesh<const D: usize> {
    pub positions: Vec<Vector<D>>,
    pub elements: Vec<u32>,
    /// The named sets of the file the mesh was read from (Gmsh physical
    /// groups); empty for generated meshes.
    pub sets: Vec<MeshSet>,
}

/// A named set of a mesh (a Gmsh physical group, a MEDIT reference, a
/// TetGen marker or region): nodes, boundary facets or elements, by index.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshSet {
    /// The group's name, or its number when the file names none.
    pub name: String,
    /// The dimension of its entities: 0 points, 1 lines, 2 surfaces, 3 volumes.
    pub dimension: usize,
    /// Every node of its entities, ascending.
    pub nodes: Vec<u32>,
    /// For a set of facets (dimension D - 1): their nodes, D per facet,
    /// each facet's nodes ascending.
    pub facets: Vec<u32>,
    /// For a set of elements (dimension D): their indices, ascending.
    pub elements: Vec<u32>,
}

/// A boundary facet (an edge in 2D, a triangle in 3D) with its nodes ordered
/// so that `Spatial::facet_area_normal` of its edges points out of the mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryFacet {
    pub nodes: Vec<u32>,
    /// The element the facet belongs to.
    pub element: u32,
}

impl<const D: usize> SimplexMesh<D>
where
    Dim<D>: Spatial<D>,
{
    /// Builds a mesh, checking that every index is in range, no element
    /// repeats a node and every position is finite. Element orientation and
    /// rest measure are checked where the body is built (`DeformableModel`).
    pub fn new(positions: Vec<Vector<D>>, elements: Vec<u32>) -> Result<Self> {
        let k = D + 1;
        if positions.is_empty() {
            return Err(PiolaError::InvalidInput("mesh has no nodes".into()));
        }
        if elements.is_empty() {
            return Err(PiolaError::InvalidInput("mesh has no elements".into()));
        }
        if !elements.len().is_multiple_of(k) {
            return Err(PiolaError::InvalidInput(format!(
                "element connectivity has {} indices, not a multiple of {k}",
                elements.len()
            )));
        }
        if let Some((i, p)) = positions
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
        {
            return Err(PiolaError::InvalidInput(format!(
                "node {i}: position {:?} is not finite",
                p.as_slice()
            )));
        }
        for (e, nodes) in elements.chunks_exact(k).enumerate() {
            for (a, &n) in nodes.iter().enumerate() {
                if n as usize >= positions.len() {
                    return Err(PiolaError::InvalidInput(format!(
                        "element {e}: node index {n} out of range (mesh has {} nodes)",
                        positions.len()
                    )));
                }
                if nodes[..a].contains(&n) {
                    return Err(PiolaError::InvalidInput(format!(
                        "element {e}: node {n} appears twice"
                    )));
                }
            }
        }
        Ok(Self {
            positions,
            elements,
            sets: Vec::new(),
        })
    }

    /// The set named `name`.
    pub fn set(&self, name: &str) -> Option<&MeshSet> {
        self.sets.iter().find(|s| s.name == name)
    }

    pub fn node_count(&self) -> usize {
        self.positions.len()
    }

    pub fn element_count(&self) -> usize {
        self.elements.len() / (D + 1)
    }

    #[inline(always)]
    pub fn element(&self, e: usize) -> &[u32] {
        &self.elements[e * (D + 1)..(e + 1) * (D + 1)]
    }

    /// The facets of `elements` that belong to exactly one of them (the
    /// surface of that part of the mesh), each's nodes ascending, D per
    /// facet, in the order of the elements and their facets.
    pub fn surface_of(&self, elements: &[u32]) -> Vec<u32> {
        let mut count: HashMap<Vec<u32>, u32> = HashMap::new();
        for &e in elements {
            for opposite in 0..=D {
                *count
                    .entry(sorted_facet(self.element(e as usize), opposite))
                    .or_insert(0) += 1;
            }
        }
        let mut out = Vec::new();
        for &e in elements {
            for opposite in 0..=D {
                let facet = sorted_facet(self.element(e as usize), opposite);
                if count[&facet] == 1 {
                    out.extend(facet);
                }
            }
        }
        out
    }

    /// Facets that belong to exactly one element, oriented outward.
    /// Sorted by element then local index, so the order is deterministic.
    pub fn boundary_facets(&self) -> Vec<BoundaryFacet> {
        let mut count: HashMap<Vec<u32>, u32> = HashMap::new();
        for e in 0..self.element_count() {
            for opposite in 0..=D {
                *count
                    .entry(sorted_facet(self.element(e), opposite))
                    .or_insert(0) += 1;
            }
        }
        let mut facets = Vec::new();
        for e in 0..self.element_count() {
            let nodes = self.element(e);
            for opposite in 0..=D {
                if count[&sorted_facet(nodes, opposite)] != 1 {
                    continue;
                }
                let mut facet: Vec<u32> = (0..=D)
                    .filter(|&a| a != opposite)
                    .map(|a| nodes[a])
                    .collect();
                let normal = self.facet_area_normal(&facet);
                let to_opposite =
                    self.positions[nodes[opposite] as usize] - self.positions[facet[0] as usize];
                if normal.dot(&to_opposite) > 0.0 {
                    facet.swap(0, 1);
                }
                facets.push(BoundaryFacet {
                    nodes: facet,
                    element: e as u32,
                });
            }
        }
        facets
    }

    /// Area-weighted normal (length = facet measure) of a facet at the rest positions.
    pub fn facet_area_normal(&self, facet: &[u32]) -> Vector<D> {
        facet_area_normal_at::<D>(&self.positions, facet)
    }
}

/// Area-weighted normal of a facet for the given node positions.
pub fn facet_area_normal_at<const D: usize>(positions: &[Vector<D>], facet: &[u32]) -> Vector<D>
where
    Dim<D>: Spatial<D>,
{
    // D - 1 <= 2 edges for the supported dimensions; a fixed array keeps the
    // per-step load evaluation free of allocation.
    let x0 = positions[facet[0] as usize];
    let mut edges = [Vector::<D>::zeros(); 2];
    for (edge, &n) in edges.iter_mut().zip(&facet[1..]) {
        *edge = positions[n as usize] - x0;
    }
    Dim::<D>::facet_area_normal(&edges[..D - 1])
}

fn sorted_facet(nodes: &[u32], opposite: usize) -> Vec<u32> {
    let mut f: Vec<u32> = nodes
        .iter()
        .enumerate()
        .filter(|&(a, _)| a != opposite)
        .map(|(_, &n)| n)
        .collect();
    f.sort_unstable();
    f
}
