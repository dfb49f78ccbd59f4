//! Values of scene files: numbers, whole numbers, vectors and colours, checked as they are
//! read so that an error points at the element at fault.

use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, SeqAccess, Visitor};

use super::MAX_COORDINATE;
use crate::{Color, Vec3};

/// A finite number that fits an `f32` (integers are accepted).
#[derive(Debug, Clone, Copy)]
pub(super) struct Num(pub(super) f32);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_any(NumVisitor)
    }
}

struct NumVisitor;

impl<'de> Visitor<'de> for NumVisitor {
    type Value = Num;

    fn visit_map<A: de::MapAccess<'de>>(self, _: A) -> std::result::Result<Num, A::Error> {
        Err(not_a_table(&self))
    }

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Num, E> {
        Ok(Num(v as f32))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Num, E> {
        Ok(Num(v as f32))
    }

    fn visit_i128<E: de::Error>(self, v: i128) -> std::result::Result<Num, E> {
        Ok(Num(v as f32))
    }

    fn visit_u128<E: de::Error>(self, v: u128) -> std::result::Result<Num, E> {
        Ok(Num(v as f32))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Num, E> {
        if v.is_nan() {
            Err(E::custom("expected a finite number, found nan"))
        } else if v.is_infinite() {
            Err(E::custom("expected a finite number, found infinity"))
        } else if !(v as f32).is_finite() {
            Err(E::custom(format!(
                "the number {v:e} is too large (the largest is about 3.4e38)"
            )))
        } else {
            Ok(Num(v as f32))
        }
    }
}

/// The error for a table or a date where a number was expected (both arrive as maps).
fn not_a_table<'de, E: de::Error>(expected: &impl Visitor<'de>) -> E {
    struct Expected<'a, V>(&'a V);
    impl<'de, V: Visitor<'de>> fmt::Display for Expected<'_, V> {
        fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
            self.0.expecting(f)
        }
    }
    E::custom(format!(
        "invalid type: a table or a date, expected {}",
        Expected(expected)
    ))
}

/// A whole number (range-checked where it is used).
#[derive(Debug, Clone, Copy)]
pub(super) struct Int(pub(super) i128);

impl<'de> Deserialize<'de> for Int {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_any(IntVisitor)
    }
}

struct IntVisitor;

impl<'de> Visitor<'de> for IntVisitor {
    type Value = Int;

    fn visit_map<A: de::MapAccess<'de>>(self, _: A) -> std::result::Result<Int, A::Error> {
        Err(not_a_table(&self))
    }

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a whole number")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Int, E> {
        Ok(Int(v.into()))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Int, E> {
        Ok(Int(v.into()))
    }

    fn visit_i128<E: de::Error>(self, v: i128) -> std::result::Result<Int, E> {
        Ok(Int(v))
    }

    fn visit_u128<E: de::Error>(self, v: u128) -> std::result::Result<Int, E> {
        Ok(Int(i128::try_from(v).unwrap_or(i128::MAX)))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Int, E> {
        Err(E::custom(format!(
            "expected a whole number (no decimal point), found {v}"
        )))
    }
}

/// Three numbers: `[x, y, z]`, or with `SCALAR` also one number standing for all three
/// (a grey colour, a uniform scale).
#[derive(Debug, Clone, Copy)]
pub(super) struct Triple<const SCALAR: bool>(pub(super) [f32; 3]);

/// A position or direction `[x, y, z]`.
pub(super) type V3 = Triple<false>;
/// A colour `[r, g, b]` or a grey `g`; also a scale `[x, y, z]` or `s`.
pub(super) type Rgb = Triple<true>;

impl<const SCALAR: bool> Triple<SCALAR> {
    pub(super) fn vec3(&self) -> Vec3 {
        Vec3::from(self.0)
    }

    pub(super) fn color(&self) -> Color {
        Color::from(self.0)
    }
}

impl<'de, const SCALAR: bool> Deserialize<'de> for Triple<SCALAR> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_any(TripleVisitor::<SCALAR>(PhantomData))
    }
}

struct TripleVisitor<const SCALAR: bool>(PhantomData<()>);

impl<const SCALAR: bool> TripleVisitor<SCALAR> {
    fn scalar<E: de::Error>(self, n: Num) -> std::result::Result<Triple<SCALAR>, E> {
        if SCALAR {
            Ok(Triple([n.0; 3]))
        } else {
            Err(E::custom(format!(
                "expected an array of 3 numbers [x, y, z], found the single number {}",
                n.0
            )))
        }
    }
}

impl<'de, const SCALAR: bool> Visitor<'de> for TripleVisitor<SCALAR> {
    type Value = Triple<SCALAR>;

    fn visit_map<A: de::MapAccess<'de>>(self, _: A) -> std::result::Result<Self::Value, A::Error> {
        Err(not_a_table(&self))
    }

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        if SCALAR {
            f.write_str("a number or an array of 3 numbers")
        } else {
            f.write_str("an array of 3 numbers [x, y, z]")
        }
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Self::Value, E> {
        self.scalar(NumVisitor.visit_i64(v)?)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Self::Value, E> {
        self.scalar(NumVisitor.visit_u64(v)?)
    }

    fn visit_i128<E: de::Error>(self, v: i128) -> std::result::Result<Self::Value, E> {
        self.scalar(NumVisitor.visit_i128(v)?)
    }

    fn visit_u128<E: de::Error>(self, v: u128) -> std::result::Result<Self::Value, E> {
        self.scalar(NumVisitor.visit_u128(v)?)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Self::Value, E> {
        self.scalar(NumVisitor.visit_f64(v)?)
    }

    fn visit_seq<A: SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Self::Value, A::Error> {
        let mut v = [0.0; 3];
        let mut n = 0usize;
        while let Some(Num(x)) = seq.next_element()? {
            if let Some(slot) = v.get_mut(n) {
                *slot = x;
            }
            n += 1;
        }
        if n == 3 {
            if !SCALAR && v.iter().any(|x| x.abs() > MAX_COORDINATE) {
                return Err(de::Error::custom(format!(
                    "coordinates must be within +-{MAX_COORDINATE:e}, found {}",
                    show(v)
                )));
            }
            Ok(Triple(v))
        } else {
            Err(de::Error::custom(format!(
                "expected an array of exactly 3 numbers, found {n} number{}",
                if n == 1 { "" } else { "s" }
            )))
        }
    }
}

/// Formats a vector or colour as it would be written in the file.
pub(super) fn show(v: [f32; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}
