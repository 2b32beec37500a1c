//! How the files' values are read, below the domains that own the files: names of kinds
//! (`names.rs`: `named_enum!`, an enum with its names, `FromStr`, `Display` and serde), internally
//! tagged TOML tables read so that each mistake keeps its line (`tagged_tables.rs`:
//! `tagged_enum!`), and arrays of exactly N numbers (`arrays.rs`: toml hands a `[f64; N]` its first
//! N elements and drops the rest without a word).

#[cfg(feature = "std")]
pub(crate) mod arrays;
pub(crate) mod names;
#[cfg(feature = "std")]
pub(crate) mod tagged_tables;
