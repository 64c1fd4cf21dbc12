//! Choices with names: the enums that a configuration file, the plan file and the command line
//! all name alike (`solver = "lrg"`, `--solver lrg`, `"solver":"lrg"`).
//!
//! One table per enum ([`choice!`](crate::choice!)) gives each value its name, the other spellings
//! accepted when parsing (`paper` for `paper_code`, `per-cluster` for `per_cluster`) and a
//! one-line description; from it come [`Choice`], `Display`, `FromStr` and serde. An unknown
//! name is [`Error::UnknownName`] listing the known ones.

use crate::error::{Error, Result};

/// An enum whose values have names.
pub trait Choice: Copy + PartialEq + Sized + 'static {
    /// What is chosen, for errors (`cover solver`, `stage`).
    const KIND: &'static str;
    /// Every value, in the order the documentation lists them.
    const ALL: &'static [Self];

    /// The value's name (in files and on the command line).
    fn name(self) -> &'static str;

    /// Other spellings that parse to this value.
    fn aliases(self) -> &'static [&'static str];

    /// One line about the value.
    fn describe(self) -> &'static str;

    /// The value named `s` (a name or an alias).
    fn from_name(s: &str) -> Result<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == s || v.aliases().contains(&s)).ok_or_else(|| {
            Error::UnknownName {
                kind: Self::KIND,
                name: s.to_string(),
                known: Self::ALL.iter().map(|v| v.name().to_string()).collect(),
            }
        })
    }

    /// Every name, in [`Choice::ALL`]'s order.
    fn names() -> Vec<&'static str> {
        Self::ALL.iter().map(|v| v.name()).collect()
    }
}

/// Implements [`Choice`], `Display`, `FromStr`, `Serialize` and `Deserialize` for an enum from a
/// table: `Variant => "name" ["alias", …]: "description"`.
#[macro_export]
#[doc(hidden)]
macro_rules! choice {
    ($ty:ident, $kind:literal, { $($var:ident => $name:literal [$($alias:literal),*]: $doc:literal),+ $(,)? }) => {
        impl $ty {
            /// The value's name (in files and on the command line).
            pub fn name(self) -> &'static str {
                match self { $($ty::$var => $name),+ }
            }
        }
        impl $crate::choice::Choice for $ty {
            const KIND: &'static str = $kind;
            const ALL: &'static [Self] = &[$($ty::$var),+];
            fn name(self) -> &'static str {
                $ty::name(self)
            }
            fn aliases(self) -> &'static [&'static str] {
                match self { $($ty::$var => &[$($alias),*]),+ }
            }
            fn describe(self) -> &'static str {
                match self { $($ty::$var => $doc),+ }
            }
        }
        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str($crate::choice::Choice::name(*self))
            }
        }
        impl ::std::str::FromStr for $ty {
            type Err = $crate::Error;
            fn from_str(s: &str) -> $crate::Result<Self> {
                <Self as $crate::choice::Choice>::from_name(s)
            }
        }
        impl ::serde::Serialize for $ty {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> ::std::result::Result<S::Ok, S::Error> {
                s.serialize_str($crate::choice::Choice::name(*self))
            }
        }
        impl<'de> ::serde::Deserialize<'de> for $ty {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> ::std::result::Result<Self, D::Error> {
                let s = <::std::borrow::Cow<'de, str> as ::serde::Deserialize>::deserialize(d)?;
                <Self as $crate::choice::Choice>::from_name(&s).map_err(::serde::de::Error::custom)
            }
        }
    };
}
