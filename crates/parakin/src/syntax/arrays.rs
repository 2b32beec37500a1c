//! Fixed-length arrays in files: exactly N numbers. (toml 0.9 hands a `[f64; N]` its first N
//! elements and drops the rest without a word: `gravity = [0.0, 0.0, -9.81]` read as (0, 0),
//! `to = [0.55, 0.5, 3.0]` as (0.55, 0.5).) Used with `#[serde(deserialize_with = ...)]`.

use serde::{Deserialize, Deserializer};

/// `values` as an array of N, or an error saying how many there were.
fn exactly<E: serde::de::Error, const N: usize>(values: Vec<f64>) -> Result<[f64; N], E> {
    let len = values.len();
    <[f64; N]>::try_from(values).map_err(|_| {
        let form = match N {
            2 => " ([x, y])",
            3 => " ([x, y, psi])",
            _ => "",
        };
        let numbers = if len == 1 { "number" } else { "numbers" };
        E::custom(format_args!("{len} {numbers} where {N} belong{form}"))
    })
}

/// `[a, b, ...]`: exactly N numbers.
pub(crate) fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    exactly(Vec::<f64>::deserialize(d)?)
}

/// An optional `[a, b, ...]` of exactly N numbers (with `#[serde(default)]` for a missing key).
pub(crate) fn option<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Option<[f64; N]>, D::Error> {
    Option::<Vec<f64>>::deserialize(d)?.map(exactly).transpose()
}

/// A list of `[a, b, ...]`, each of exactly N numbers.
pub(crate) fn list<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Vec<[f64; N]>, D::Error> {
    Vec::<Vec<f64>>::deserialize(d)?.into_iter().map(exactly).collect()
}
