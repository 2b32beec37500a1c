//! Enums with a name in files and on the command line: one macro gives each its list of values,
//! its names, `FromStr`, `Display` and (with `std`) serde, deserialised from the name, so an
//! unknown one is refused with the enum's own message (and, in a file, its line).

/// `named_enum! { /// docs
///     pub enum Kind { /// docs
///         A = "a", B = "b" } unknown = |name| ("kind", ": a or b") }`: an unknown name is
/// [`InputError::UnknownName`](crate::InputError::UnknownName) "kind `name`: a or b".
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),+ $(,)?
        }
        unknown = |$other:ident| $message:expr
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every value, in the order the documentation lists them.
            pub const ALL: [$name; [$($text),+].len()] = [$($name::$variant),+];

            /// The name in files and on the command line.
            #[must_use]
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl core::str::FromStr for $name {
            type Err = $crate::error::Error;
            fn from_str($other: &str) -> $crate::error::Result<Self> {
                match $other {
                    $($text => Ok($name::$variant),)+
                    _ => {
                        let (what, expected) = $message;
                        Err($crate::error::Error::Input($crate::error::InputError::UnknownName { what, name: $other.into(), expected }))
                    }
                }
            }
        }

        #[cfg(feature = "std")]
        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> core::result::Result<Self, D::Error> {
                let s = <alloc::string::String as serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(|e: $crate::error::Error| serde::de::Error::custom(e))
            }
        }

        #[cfg(feature = "std")]
        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> core::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }
    };
}

pub(crate) use named_enum;
