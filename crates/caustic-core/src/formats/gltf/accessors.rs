//! Accessor data, decoded by the `gltf` crate's accessor iterators (strided elements,
//! sparse substitution, little-endian components) from byte ranges checked here first.
//!
//! The crate's own entry points are not used as they are: `mesh::Reader::read_positions`
//! reads every POSITION as `f32` whatever its component type (quantised positions would
//! be garbage), `read_tex_coords` and `read_indices` reach `unreachable!()` on component
//! types that the spec forbids but the validator lets through, and `accessor::Iter::new`
//! computes `count - 1` and the end offsets unchecked (a zero count underflows) and returns
//! `None` without saying what is wrong. So every range is checked here, with a message
//! naming the accessor, and the crate's iterators are built over the checked slices. No
//! memory is reserved from a count before the bytes behind it are known to be there; an
//! accessor without a buffer view (its elements are zeros but for sparse values) is held
//! to [`MAX_UNBACKED_BYTES`] decoded, since nothing in the file bounds it.

use gltf::accessor::util::{Item, ItemIter, SparseIndicesIter, SparseIter};
use gltf::accessor::{DataType, Iter};

use super::Importer;
use crate::Result;

/// The most an accessor without a buffer view may decode to (its elements as `f64`): a
/// few hundred bytes of JSON must not be able to ask for gigabytes of zeros. The same
/// bound as a decoded image's.
pub(super) const MAX_UNBACKED_BYTES: usize = 512 << 20;

/// An accessor whose byte ranges have been checked.
pub(super) struct Checked<'a> {
    /// Components per element.
    pub dims: usize,
    count: usize,
    /// The component type.
    pub ty: DataType,
    /// Whether integer components are normalised.
    pub normalized: bool,
    /// The bytes from the first element to the end of the last, and the stride.
    base: Option<(&'a [u8], usize)>,
    /// Sparse indices (exactly their bytes), their size in bytes, and the values (exactly
    /// theirs).
    sparse: Option<(&'a [u8], usize, &'a [u8])>,
}

impl Importer<'_> {
    /// Checks an accessor's byte ranges (and sparse indices) against its buffer views.
    pub(super) fn accessor(&self, acc: &gltf::Accessor, what: &str) -> Result<Checked<'_>> {
        let i = acc.index();
        let dims = acc.dimensions().multiplicity();
        let ty = acc.data_type();
        let elem = ty.size() * dims;
        let count = acc.count();
        let name = format!("accessors[{i}] ({what})");
        // The sparse iterator counts elements in a u32. This bound is also all that limits
        // an accessor without a buffer view, whose elements are zeros (but for its sparse
        // values) however many it declares.
        count
            .checked_mul(dims)
            .filter(|&n| n <= 1 << 31)
            .ok_or_else(|| self.err(format!("{name}: count {count} is too large")))?;
        let fit = |bytes: &[u8], offset: usize, stride: usize, n: usize, part: &str| {
            if n == 0 {
                return Ok(0..0);
            }
            let end = offset
                .checked_add(stride.saturating_mul(n - 1))
                .and_then(|x| x.checked_add(elem));
            match end {
                Some(end) if end <= bytes.len() => Ok(offset..end),
                _ => Err(self.err(format!(
                    "{name}: {part}{n} elements of {elem} bytes from byte offset {offset} \
                     (stride {stride}) do not fit in the {} bytes of their buffer view",
                    bytes.len()
                ))),
            }
        };
        let decoded = count * dims * size_of::<f64>();
        if acc.view().is_none() && decoded > MAX_UNBACKED_BYTES {
            return Err(self.err(format!(
                "{name}: {count} elements without a buffer view would decode to {} MB of \
                 zeros, more than the {} MB allowed",
                decoded >> 20,
                MAX_UNBACKED_BYTES >> 20
            )));
        }
        let mut base = None;
        if let Some(view) = acc.view() {
            let bytes = self.view_bytes(&view, &name)?;
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(self.err(format!(
                    "{name}: bufferViews[{}] has byteStride {stride}, less than the {elem} bytes \
                     of one element",
                    view.index()
                )));
            }
            let range = fit(bytes, acc.offset(), stride, count, "")?;
            base = Some((&bytes[range], stride));
        }
        let mut sparse = None;
        if let Some(s) = acc.sparse() {
            let n = s.count();
            let ind = s.indices();
            let ibytes = self.view_bytes(&ind.view(), &name)?;
            let isize = ind.index_type().size();
            let ioff = ind.offset();
            let iend = ioff.saturating_add(n.saturating_mul(isize));
            if iend > ibytes.len() {
                return Err(self.err(format!(
                    "{name}: its sparse indices overrun their buffer view"
                )));
            }
            let ibytes = &ibytes[ioff..iend];
            let vals = s.values();
            let vbytes = self.view_bytes(&vals.view(), &name)?;
            let vbytes = &vbytes[fit(vbytes, vals.offset(), elem, n, "sparse values: ")?];
            // The crate's sparse iterator substitutes values in one pass, so the indices
            // must rise strictly, as the spec requires.
            let mut previous = None;
            for target in index_iter(ibytes, isize) {
                let target = target as usize;
                if target >= count {
                    return Err(self.err(format!(
                        "{name}: sparse index {target} is out of range (count {count})"
                    )));
                }
                if let Some(p) = previous
                    && target <= p
                {
                    return Err(self.err(format!(
                        "{name}: sparse index {target} follows {p}; sparse indices must increase"
                    )));
                }
                previous = Some(target);
            }
            sparse = Some((ibytes, isize, vbytes));
        }
        Ok(Checked {
            dims,
            count,
            ty,
            normalized: acc.normalized(),
            base,
            sparse,
        })
    }

    /// A float attribute of `want` components.
    pub(super) fn attribute(
        &self,
        acc: &gltf::Accessor,
        want: usize,
        what: &str,
    ) -> Result<Vec<f64>> {
        let data = self.accessor(acc, what)?;
        let dims = data.dims;
        if dims != want {
            return Err(self.err(format!(
                "accessors[{}] ({what}) has {dims} components per element, expected {want}",
                acc.index()
            )));
        }
        let data = data.decode();
        if let Some(bad) = data.iter().position(|v| !v.is_finite() || v.abs() > 1e15) {
            return Err(self.err(format!(
                "accessors[{}] ({what}): element {} is not a finite number in range",
                acc.index(),
                bad / want
            )));
        }
        Ok(data)
    }
}

impl Checked<'_> {
    /// Every component of every element, as f64 (exact for u32 indices), normalised
    /// integers mapped to [0, 1] or [-1, 1]. Only for 1 to 4 components per element
    /// (callers check `dims` first); anything else reads as no data.
    pub fn decode(&self) -> Vec<f64> {
        match self.ty {
            DataType::I8 => self.decode_as::<i8>(),
            DataType::U8 => self.decode_as::<u8>(),
            DataType::I16 => self.decode_as::<i16>(),
            DataType::U16 => self.decode_as::<u16>(),
            DataType::U32 => self.decode_as::<u32>(),
            DataType::F32 => self.decode_as::<f32>(),
        }
    }

    fn decode_as<C: Component + Element>(&self) -> Vec<f64> {
        match self.dims {
            1 => self.decode_elements::<C>(),
            2 => self.decode_elements::<[C; 2]>(),
            3 => self.decode_elements::<[C; 3]>(),
            4 => self.decode_elements::<[C; 4]>(),
            _ => Vec::new(),
        }
    }

    fn decode_elements<E: Element>(&self) -> Vec<f64> {
        let size = std::mem::size_of::<E>();
        let base = self
            .base
            .map(|(bytes, stride)| ItemIter::new(bytes, stride));
        let iter: Iter<E> = match (base, self.sparse) {
            (Some(base), None) => Iter::Standard(base),
            // No buffer view: zeros, with the sparse values (if any) in place.
            (base, sparse) => {
                let (indices, isize, values) = sparse.unwrap_or((&[], 1, &[]));
                Iter::Sparse(SparseIter::with_base_count(
                    base,
                    self.count,
                    index_iter(indices, isize),
                    ItemIter::new(values, size),
                ))
            }
        };
        let mut out = Vec::with_capacity(self.count * self.dims);
        for e in iter {
            e.push(self.normalized, &mut out);
        }
        out
    }
}

/// Sparse indices of `size` bytes each.
fn index_iter(bytes: &[u8], size: usize) -> SparseIndicesIter<'_> {
    match size {
        1 => SparseIndicesIter::U8(ItemIter::new(bytes, 1)),
        2 => SparseIndicesIter::U16(ItemIter::new(bytes, 2)),
        _ => SparseIndicesIter::U32(ItemIter::new(bytes, 4)),
    }
}

/// A component type of accessor data.
trait Component: Item + Copy {
    /// The value, normalised (unsigned to [0, 1], signed to [-1, 1]) when asked.
    fn value(self, normalized: bool) -> f64;
}

macro_rules! component {
    ($t:ty, $max:expr) => {
        impl Component for $t {
            fn value(self, normalized: bool) -> f64 {
                let v = self as f64;
                // Signed: the most negative value is clamped to -1.
                if normalized { (v / $max).max(-1.0) } else { v }
            }
        }
    };
    ($t:ty) => {
        // u32 and f32 are never normalised.
        impl Component for $t {
            fn value(self, _: bool) -> f64 {
                self as f64
            }
        }
    };
}
component!(i8, 127.0);
component!(u8, 255.0);
component!(i16, 32767.0);
component!(u16, 65535.0);
component!(u32);
component!(f32);

/// An element of accessor data: a scalar component or an array of them.
trait Element: Item {
    /// Appends the element's components.
    fn push(self, normalized: bool, out: &mut Vec<f64>);
}

macro_rules! scalar_element {
    ($($t:ty),*) => {$(
        impl Element for $t {
            fn push(self, normalized: bool, out: &mut Vec<f64>) {
                out.push(self.value(normalized));
            }
        }
    )*};
}
scalar_element!(i8, u8, i16, u16, u32, f32);

impl<C: Component, const N: usize> Element for [C; N]
where
    [C; N]: Item,
{
    fn push(self, normalized: bool, out: &mut Vec<f64>) {
        out.extend(self.map(|c| c.value(normalized)));
    }
}
