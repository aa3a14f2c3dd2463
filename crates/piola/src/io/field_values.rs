//! The values of a frame's chosen cell or point field, held with the
//! component count its `.vtu` array has (1, 3 or 9), so a frame holds no
//! padding and is written without a copy.

use super::vtk::Field;

/// One field's values per cell or point.
pub(super) enum FieldValues {
    Scalar(Vec<f64>),
    Vector(Vec<[f64; 3]>),
    Tensor(Vec<[f64; 9]>),
}

/// A run of a [`FieldValues`], to fill on its own (one chunk of cells).
pub(super) enum FieldSlice<'a> {
    Scalar(&'a mut [f64]),
    Vector(&'a mut [[f64; 3]]),
    Tensor(&'a mut [[f64; 9]]),
}

/// The first N of a value given as 9 (a scalar or vector in the first
/// entries, as [`super::series::CellField::value`] gives them).
fn first<const N: usize>(value: [f64; 9]) -> [f64; N] {
    std::array::from_fn(|k| value[k])
}

impl FieldValues {
    /// No values yet, of a field with `components` (1, 3 or 9).
    pub(super) fn new(components: usize) -> Self {
        match components {
            1 => FieldValues::Scalar(Vec::new()),
            3 => FieldValues::Vector(Vec::new()),
            _ => FieldValues::Tensor(Vec::new()),
        }
    }

    pub(super) fn len(&self) -> usize {
        match self {
            FieldValues::Scalar(v) => v.len(),
            FieldValues::Vector(v) => v.len(),
            FieldValues::Tensor(v) => v.len(),
        }
    }

    /// Appends `values`, each given as 9.
    pub(super) fn extend(&mut self, values: impl IntoIterator<Item = [f64; 9]>) {
        let values = values.into_iter();
        match self {
            FieldValues::Scalar(v) => v.extend(values.map(|x| x[0])),
            FieldValues::Vector(v) => v.extend(values.map(first::<3>)),
            FieldValues::Tensor(v) => v.extend(values),
        }
    }

    /// Grows by `count` values to fill, returned in runs of `chunk`.
    pub(super) fn grow(&mut self, count: usize, chunk: usize) -> Vec<FieldSlice<'_>> {
        let from = self.len();
        match self {
            FieldValues::Scalar(v) => {
                v.resize(from + count, 0.0);
                v[from..]
                    .chunks_mut(chunk)
                    .map(FieldSlice::Scalar)
                    .collect()
            }
            FieldValues::Vector(v) => {
                v.resize(from + count, [0.0; 3]);
                v[from..]
                    .chunks_mut(chunk)
                    .map(FieldSlice::Vector)
                    .collect()
            }
            FieldValues::Tensor(v) => {
                v.resize(from + count, [0.0; 9]);
                v[from..]
                    .chunks_mut(chunk)
                    .map(FieldSlice::Tensor)
                    .collect()
            }
        }
    }

    /// The values as the `.vtu` array `name`.
    pub(super) fn field<'a>(&'a self, name: &'a str) -> Field<'a> {
        match self {
            FieldValues::Scalar(v) => Field::Scalar(name, v),
            FieldValues::Vector(v) => Field::Vector(name, v),
            FieldValues::Tensor(v) => Field::Tensor(name, v),
        }
    }
}

impl FieldSlice<'_> {
    /// Sets value k, given as 9.
    pub(super) fn set(&mut self, k: usize, value: [f64; 9]) {
        match self {
            FieldSlice::Scalar(v) => v[k] = value[0],
            FieldSlice::Vector(v) => v[k] = first::<3>(value),
            FieldSlice::Tensor(v) => v[k] = value,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_keep_the_components_of_their_field() {
        let value: [f64; 9] = std::array::from_fn(|k| k as f64);
        let mut vector = FieldValues::new(3);
        vector.extend([value]);
        for mut part in vector.grow(3, 2) {
            part.set(0, value);
        }
        let FieldValues::Vector(v) = &vector else {
            panic!("a 3-component field holds vectors");
        };
        assert_eq!(
            v,
            &[[0.0, 1.0, 2.0], [0.0, 1.0, 2.0], [0.0; 3], [0.0, 1.0, 2.0]]
        );
        let mut scalar = FieldValues::new(1);
        scalar.extend([value, value]);
        let FieldValues::Scalar(v) = &scalar else {
            panic!("a 1-component field holds scalars");
        };
        assert_eq!((scalar.len(), v.as_slice()), (2, &[0.0, 0.0][..]));
    }
}
