//! Coded values, each declared once: an enum with its table of integer codes, names and
//! meanings ([`coded!`](crate::coded)), and sets of status bits with theirs
//! ([`flags!`](crate::flags), on the `bitflags` crate).
//!
//! From one table come the enum, its integer code (the FMU variables and telemetry carry
//! codes), its name (telemetry, JSON files), the text a variable's description gives, and the
//! range an FMU parameter takes. Adding a variant is one line.
//!
//! # Example
//!
//! ```
//! use teleop_core::codes::CodeList;
//! use teleop_core::controller::Mode;
//!
//! assert_eq!(Mode::Clutched.code(), 2);
//! assert_eq!(Mode::from_code(1), Some(Mode::Enabled));
//! assert_eq!(Mode::from_name("disabled"), Some(Mode::Disabled));
//! assert_eq!(i32::from(Mode::Enabled), 1);
//! assert!(Mode::try_from(7).is_err());
//! assert_eq!(CodeList::<Mode>::new().to_string(), "0 disabled, 1 enabled, 2 clutched");
//! ```

use core::fmt::{self, Write as _};
use core::marker::PhantomData;

#[doc(hidden)]
pub use bitflags as __bitflags;

/// One row of a code table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Code<T: 'static> {
    /// The value.
    pub value: T,
    /// Its integer code.
    pub code: i32,
    /// Its name (snake_case; as telemetry and the JSON files spell it).
    pub name: &'static str,
    /// What it means, for people.
    pub meaning: &'static str,
}

/// An enum with one table of codes (implemented by [`coded!`](crate::coded)).
pub trait Coded: Copy + PartialEq + 'static {
    /// The type's name (an FMU enumeration type is named after it).
    const TYPE_NAME: &'static str;
    /// Every value, in code order.
    const TABLE: &'static [Code<Self>];

    /// The integer code.
    fn code(self) -> i32;

    /// The value of `code`, if there is one.
    fn from_code(code: i32) -> Option<Self>;

    /// The value named `name`.
    fn from_name(name: &str) -> Option<Self> {
        Self::TABLE.iter().find(|c| c.name == name).map(|c| c.value)
    }

    /// Its row of the table.
    fn row(self) -> &'static Code<Self> {
        Self::TABLE.iter().find(|c| c.value == self).expect("every value has a row (the macro makes both)")
    }

    /// Its name.
    fn name(self) -> &'static str {
        self.row().name
    }

    /// What it means.
    fn meaning(self) -> &'static str {
        self.row().meaning
    }

    /// The smallest code.
    fn min_code() -> i32 {
        Self::TABLE.iter().map(|c| c.code).min().unwrap_or(0)
    }

    /// The largest code.
    fn max_code() -> i32 {
        Self::TABLE.iter().map(|c| c.code).max().unwrap_or(0)
    }
}

/// The rows of `T`'s table as `(code, name, meaning)`, in code order: the items of an FMU
/// enumeration type named [`Coded::TYPE_NAME`].
///
/// ```
/// use teleop_core::controller::Mode;
/// let items: Vec<_> = teleop_core::codes::items::<Mode>().map(|(c, n, _)| (c, n)).collect();
/// assert_eq!(items, [(0, "disabled"), (1, "enabled"), (2, "clutched")]);
/// ```
pub fn items<T: Coded>() -> impl Iterator<Item = (i32, &'static str, &'static str)> {
    T::TABLE.iter().map(|c| (c.code, c.name, c.meaning))
}

/// A code that is not in its table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownCode {
    /// The table's type.
    pub type_name: &'static str,
    /// The code.
    pub code: i32,
}

impl fmt::Display for UnknownCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} is not a code of {}", self.code, self.type_name)
    }
}

/// The codes of `T` as a description reads them: with their names (`0 disabled, 1 enabled,
/// 2 clutched`, [`CodeList::new`]) or their meanings ([`CodeList::meanings`]).
pub struct CodeList<T> {
    meanings: bool,
    of: PhantomData<T>,
}

impl<T> CodeList<T> {
    /// Codes and names.
    pub fn new() -> Self {
        CodeList { meanings: false, of: PhantomData }
    }

    /// Codes and meanings.
    pub fn meanings() -> Self {
        CodeList { meanings: true, of: PhantomData }
    }
}

impl<T> Default for CodeList<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Coded> fmt::Display for CodeList<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, c) in T::TABLE.iter().enumerate() {
            write!(f, "{}{} ", if k == 0 { "" } else { ", " }, c.code)?;
            if self.meanings {
                f.write_str(c.meaning)?;
            } else {
                for ch in c.name.chars() {
                    f.write_char(if ch == '_' { ' ' } else { ch })?;
                }
            }
        }
        Ok(())
    }
}

/// Declares an enum and its code table at once:
///
/// ```
/// teleop_core::coded! {
///     /// What a light shows.
///     #[derive(Default)]
///     pub enum Light {
///         Off = 0, "off", "dark";
///         #[default]
///         On = 1, "on", "lit";
///     }
/// }
/// assert_eq!(Light::On.code(), 1);
/// assert_eq!(Light::default(), Light::On);
/// assert_eq!(Light::from_name("off"), Some(Light::Off));
/// ```
///
/// Each variant: `Name = code, "name", "meaning";` (its doc comment is made from them).
/// Attributes before the enum (derives, serde) and before a variant pass through; the enum
/// always derives `Clone, Copy, Debug, PartialEq, Eq` and converts to and from `i32`.
#[macro_export]
macro_rules! coded {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $code:literal, $text:literal, $meaning:literal; )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        $vis enum $name {
            $(
                #[doc = concat!("Code ", stringify!($code), " `", $text, "`: ", $meaning, ".")]
                $(#[$vmeta])*
                $variant,
            )+
        }

        impl $crate::codes::Coded for $name {
            const TYPE_NAME: &'static str = stringify!($name);
            const TABLE: &'static [$crate::codes::Code<Self>] = &[
                $( $crate::codes::Code { value: $name::$variant, code: $code, name: $text, meaning: $meaning }, )+
            ];
            fn code(self) -> i32 {
                match self { $( $name::$variant => $code, )+ }
            }
            fn from_code(code: i32) -> Option<Self> {
                match code { $( $code => Some($name::$variant), )+ _ => None }
            }
        }

        impl $name {
            /// The integer code.
            pub fn code(self) -> i32 {
                $crate::codes::Coded::code(self)
            }
            /// The value of `code`, if there is one.
            pub fn from_code(code: i32) -> Option<Self> {
                <Self as $crate::codes::Coded>::from_code(code)
            }
            /// Its name.
            pub fn name(self) -> &'static str {
                $crate::codes::Coded::name(self)
            }
            /// The value named `name`.
            pub fn from_name(name: &str) -> Option<Self> {
                <Self as $crate::codes::Coded>::from_name(name)
            }
        }

        impl From<$name> for i32 {
            fn from(v: $name) -> i32 {
                $crate::codes::Coded::code(v)
            }
        }

        impl TryFrom<i32> for $name {
            type Error = $crate::codes::UnknownCode;
            fn try_from(code: i32) -> Result<Self, Self::Error> {
                <$name as $crate::codes::Coded>::from_code(code)
                    .ok_or($crate::codes::UnknownCode { type_name: stringify!($name), code })
            }
        }
    };
}

/// One bit of a [`flags!`](crate::flags) set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Flag<T: 'static> {
    /// The bit.
    pub value: T,
    /// Its name (snake_case).
    pub name: &'static str,
    /// What it means.
    pub meaning: &'static str,
}

/// Declares a `bitflags` set and its table of names and meanings at once:
///
/// ```
/// teleop_core::flags! {
///     /// Lamp faults.
///     pub struct Faults: u32 {
///         BULB = 1, "bulb", "the bulb is out";
///         FUSE = 4, "fuse", "the fuse blew";
///     }
/// }
/// let f = Faults::BULB | Faults::FUSE;
/// assert_eq!(f.bits(), 5);
/// assert_eq!(f.names().collect::<Vec<_>>(), ["bulb", "fuse"]);
/// assert_eq!(i32::from(f), 5);
/// assert!(Faults::try_from(2).is_err(), "bit 2 is not a fault");
/// ```
///
/// Besides `bitflags`' API: `TABLE`, `names()`, and conversions to and from `i32` (an
/// unknown bit is refused).
#[macro_export]
macro_rules! flags {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident: $bits:ty {
            $( $flag:ident = $value:literal, $text:literal, $meaning:literal; )+
        }
    ) => {
        $crate::codes::__bitflags::bitflags! {
            $(#[$meta])*
            #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
            $vis struct $name: $bits {
                $(
                    #[doc = concat!("Bit ", stringify!($value), " `", $text, "`: ", $meaning, ".")]
                    const $flag = $value;
                )+
            }
        }

        impl $name {
            /// Every bit, its name and meaning.
            pub const TABLE: &'static [$crate::codes::Flag<$name>] = &[
                $( $crate::codes::Flag { value: $name::$flag, name: $text, meaning: $meaning }, )+
            ];

            /// The names of the bits that are set, lowest first.
            pub fn names(self) -> impl Iterator<Item = &'static str> {
                Self::TABLE.iter().filter(move |f| self.contains(f.value)).map(|f| f.name)
            }
        }

        impl From<$name> for i32 {
            fn from(v: $name) -> i32 {
                v.bits() as i32
            }
        }

        impl TryFrom<i32> for $name {
            type Error = $crate::codes::UnknownCode;
            fn try_from(code: i32) -> Result<Self, Self::Error> {
                <$bits>::try_from(code)
                    .ok()
                    .and_then($name::from_bits)
                    .ok_or($crate::codes::UnknownCode { type_name: stringify!($name), code })
            }
        }
    };
}

/// The bits of a [`flags!`](crate::flags) set as a description reads them: `1 a, 2 b`.
pub struct FlagList<'a, T: 'static>(pub &'a [Flag<T>]);

impl<T: bitflags::Flags> fmt::Display for FlagList<'_, T>
where
    T::Bits: fmt::Display,
{
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, b) in self.0.iter().enumerate() {
            let sep = if k == 0 { "" } else { ", " };
            write!(f, "{sep}{} {}", b.value.bits(), b.meaning)?;
        }
        Ok(())
    }
}
