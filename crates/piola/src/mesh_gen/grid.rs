//! Structured simplicial grids of a box: every cell of a regular grid split
//! into the D! simplices of the Kuhn (Freudenthal) triangulation — one simplex
//! per ordering of the axes, walking from the cell's (0,..,0) corner to its
//! (1,..,1) corner one axis step at a time. In 3D that is 6 tetrahedra per
//! cube, in 2D 2 triangles per square; neighbouring cells match conformingly.

use crate::deformable::SimplexMesh;
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};

/// A box `[origin, origin + size]` divided into `cells[k]` cells along axis k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec<const D: usize> {
    pub origin: Vector<D>,
    pub size: Vector<D>,
    pub cells: [usize; D],
}

/// The Kuhn-split mesh of a box, every simplex positively oriented.
pub fn structured_grid<const D: usize>(spec: &GridSpec<D>) -> Result<SimplexMesh<D>>
where
    Dim<D>: Spatial<D>,
{
    if spec.cells.contains(&0) || !spec.size.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(PiolaError::InvalidInput(format!(
            "grid needs positive size {:?} and at least one cell per axis {:?}",
            spec.size.as_slice(),
            spec.cells
        )));
    }
    let nodes_per_axis: [usize; D] = std::array::from_fn(|k| spec.cells[k] + 1);
    let node_index = |ijk: &[usize; D]| -> u32 {
        let mut idx = 0;
        for k in (0..D).rev() {
            idx = idx * nodes_per_axis[k] + ijk[k];
        }
        idx as u32
    };
    let node_count: usize = nodes_per_axis.iter().product();
    let mut positions = Vec::with_capacity(node_count);
    for flat in 0..node_count {
        let ijk = unflatten(flat, &nodes_per_axis);
        positions.push(Vector::<D>::from_fn(|k, _| {
            spec.origin[k] + spec.size[k] * ijk[k] as f64 / spec.cells[k] as f64
        }));
    }
    let permutations = permutations::<D>();
    let cell_count: usize = spec.cells.iter().product();
    let mut elements = Vec::with_capacity(cell_count * permutations.len() * (D + 1));
    for flat in 0..cell_count {
        let cell = unflatten(flat, &spec.cells);
        for perm in &permutations {
            let start = elements.len();
            let mut corner = cell;
            elements.push(node_index(&corner));
            for &axis in perm {
                corner[axis] += 1;
                elements.push(node_index(&corner));
            }
            // Odd permutations give negatively oriented simplices: swap two nodes.
            if permutation_is_odd(perm) {
                elements.swap(start + 1, start + 2);
            }
        }
    }
    SimplexMesh::new(positions, elements)
}

fn unflatten<const D: usize>(mut flat: usize, extent: &[usize; D]) -> [usize; D] {
    let mut out = [0; D];
    for k in 0..D {
        out[k] = flat % extent[k];
        flat /= extent[k];
    }
    out
}

/// All orderings of the D axes, in lexicographic order.
fn permutations<const D: usize>() -> Vec<[usize; D]> {
    fn extend<const D: usize>(prefix: &mut Vec<usize>, out: &mut Vec<[usize; D]>) {
        if prefix.len() == D {
            out.push(std::array::from_fn(|i| prefix[i]));
            return;
        }
        for axis in 0..D {
            if !prefix.contains(&axis) {
                prefix.push(axis);
                extend::<D>(prefix, out);
                prefix.pop();
            }
        }
    }
    let mut out = Vec::new();
    extend::<D>(&mut Vec::new(), &mut out);
    out
}

fn permutation_is_odd(perm: &[usize]) -> bool {
    let mut inversions = 0;
    for i in 0..perm.len() {
        for j in i + 1..perm.len() {
            if perm[i] > perm[j] {
                inversions += 1;
            }
        }
    }
    inversions % 2 == 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_beam_counts_and_orientation() {
        let spec = GridSpec::<3> {
            origin: Vector::<3>::zeros(),
            size: Vector::<3>::new(0.4, 0.1, 0.1),
            cells: [40, 10, 10],
        };
        let mesh = structured_grid(&spec).unwrap();
        assert_eq!(mesh.element_count(), 24_000);
        assert_eq!(mesh.node_count(), 4_961);
        let mut volume = 0.0;
        for e in 0..mesh.element_count() {
            let n = mesh.element(e);
            let x0 = mesh.positions[n[0] as usize];
            let ds = crate::Matrix::<3>::from_columns(&[
                mesh.positions[n[1] as usize] - x0,
                mesh.positions[n[2] as usize] - x0,
                mesh.positions[n[3] as usize] - x0,
            ]);
            let v = Dim::<3>::determinant(&ds) / 6.0;
            assert!(v > 0.0);
            volume += v;
        }
        // The tets tile the box exactly (up to rounding of the sum).
        assert!((volume - 0.004).abs() < 1e-15 * 24_000.0);
    }

    #[test]
    fn rectangle_boundary_is_its_perimeter() {
        let spec = GridSpec::<2> {
            origin: Vector::<2>::zeros(),
            size: Vector::<2>::new(2.0, 1.0),
            cells: [4, 2],
        };
        let mesh = structured_grid(&spec).unwrap();
        assert_eq!(mesh.element_count(), 16);
        let facets = mesh.boundary_facets();
        assert_eq!(facets.len(), 12);
        let perimeter: f64 = facets
            .iter()
            .map(|f| mesh.facet_area_normal(&f.nodes).norm())
            .sum();
        assert!((perimeter - 6.0).abs() < 1e-14);
        // Outward: the normals of a closed boundary sum to zero.
        let sum: Vector<2> = facets
            .iter()
            .map(|f| mesh.facet_area_normal(&f.nodes))
            .sum();
        assert!(sum.norm() < 1e-14);
        let centre = Vector::<2>::new(1.0, 0.5);
        for f in &facets {
            let mid =
                (mesh.positions[f.nodes[0] as usize] + mesh.positions[f.nodes[1] as usize]) / 2.0;
            assert!(mesh.facet_area_normal(&f.nodes).dot(&(mid - centre)) > 0.0);
        }
    }
}
