//! Parameters declared once, as a table beside the part they belong to.
//!
//! `parameters!` turns one table per part (field, type, default,
//! provenance, plausible range with its unit and reason) into the part's parameter struct (its
//! serde names are the field names), its `Default`, the list of its [`Field`]s (what the docs
//! check reads) and its validation: every number finite and inside its plausible range, then
//! the part's own relations between fields. A sign is a range: `> 0` is a lower bound above
//! zero. The ranges are generous (roughly a tenth to ten times the default for scales, physical
//! limits for temperatures and ratios) and exist to refuse nonsense such as a supply pressure of
//! 1e300 Pa, whose spool velocities overflow, before any work.

use crate::error::{show, Validator};
use crate::numeric::Table;

/// One plausible range: `lo ≤ value ≤ hi` in `unit`, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Smallest plausible value.
    pub lo: f64,
    /// Largest plausible value.
    pub hi: f64,
    /// Unit of `lo` and `hi` (`-` for a pure number).
    pub unit: &'static str,
    /// Why: the default and what real parts span.
    pub why: &'static str,
}

/// [`Range`] `lo ..= hi` in `unit`, because `why`.
pub const fn within(lo: f64, hi: f64, unit: &'static str, why: &'static str) -> Range {
    Range { lo, hi, unit, why }
}

impl Range {
    /// Whether `value` lies in the range.
    pub fn contains(&self, value: f64) -> bool {
        (self.lo..=self.hi).contains(&value)
    }

    /// The reason of an out-of-range value: the range, its unit and where it comes from.
    pub fn reason(&self) -> String {
        let unit = if self.unit == "-" {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "must lie in [{}, {}]{unit} ({})",
            self.lo, self.hi, self.why
        )
    }

    /// Records in `v` a `value` of field `name` that is not finite or outside the range.
    fn check(&self, v: &mut Validator, name: &str, value: f64) {
        if v.finite(name, value) && !self.contains(value) {
            v.fail(name, show(value), self.reason());
        }
    }
}

/// What values a field may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plausible {
    /// Any (a flag or a name).
    Any,
    /// A number, or every entry of a list, in this range.
    In(Range),
    /// Entry `i` of a fixed-size list in range `i`.
    Entries(&'static [Range]),
    /// A table's breakpoints `x` and values `y`.
    Table {
        /// Range of every breakpoint.
        x: Range,
        /// Range of every value.
        y: Range,
    },
}

/// [`Plausible::In`] `lo ..= hi` in `unit`, because `why`: a number, or every entry of a list.
pub const fn range(lo: f64, hi: f64, unit: &'static str, why: &'static str) -> Plausible {
    Plausible::In(within(lo, hi, unit, why))
}

/// [`Plausible::Entries`]: entry `i` of a fixed-size list in `ranges[i]`.
pub const fn entries(ranges: &'static [Range]) -> Plausible {
    Plausible::Entries(ranges)
}

/// [`Plausible::Table`]: breakpoints in `x`, values in `y`.
pub const fn table(x: Range, y: Range) -> Plausible {
    Plausible::Table { x, y }
}

/// [`Plausible::Any`]: a flag or a name.
pub const ANY: Plausible = Plausible::Any;

/// One declared parameter: its name in the files, provenance and plausible values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// Field name (serde name).
    pub name: &'static str,
    /// Where the default comes from: `S` a public source, `L` a textbook value, `R` a physically
    /// reasoned estimate, `P` the paper, `–` a setting.
    pub provenance: &'static str,
    /// Its plausible values.
    pub plausible: Plausible,
}

impl Field {
    /// The unit of the field (a table's: `y over x`; a list of entries: theirs, joined).
    pub fn unit(&self) -> String {
        match self.plausible {
            Plausible::Any => "–".into(),
            Plausible::In(r) => r.unit.into(),
            Plausible::Entries(rs) => rs.iter().map(|r| r.unit).collect::<Vec<_>>().join(", "),
            Plausible::Table { x, y } => format!("{} over {}", y.unit, x.unit),
        }
    }

    /// The range of a number at `sub` within the field: `""` (the field), `[i]` (entry `i`),
    /// `.x[i]` / `.y[i]` (a table's).
    pub fn range_at(&self, sub: &str) -> Option<Range> {
        let index =
            |s: &str| -> Option<usize> { s.strip_prefix('[')?.strip_suffix(']')?.parse().ok() };
        match self.plausible {
            Plausible::Any => None,
            Plausible::In(r) => (sub.is_empty() || index(sub).is_some()).then_some(r),
            Plausible::Entries(rs) => rs.get(index(sub)?).copied(),
            Plausible::Table { x, y } => match sub.get(..2)? {
                ".x" => index(&sub[2..]).map(|_| x),
                ".y" => index(&sub[2..]).map(|_| y),
                _ => None,
            },
        }
    }
}

/// A field's value checked against its [`Plausible`] values.
pub trait Checked {
    /// Records in `v` what of `self`, field `name`, is not plausible.
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible);
}

impl Checked for f64 {
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible) {
        match plausible {
            Plausible::In(r) => r.check(v, name, *self),
            _ => {
                v.finite(name, *self);
            }
        }
    }
}

impl Checked for usize {
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible) {
        (*self as f64).check(v, name, plausible);
    }
}

/// Each entry in the field's range (`In`), or entry `i` in range `i` (`Entries`).
impl Checked for [f64] {
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible) {
        for (i, &x) in self.iter().enumerate() {
            let entry = match plausible {
                Plausible::Entries(rs) => rs.get(i).map_or(Plausible::Any, |r| Plausible::In(*r)),
                other => *other,
            };
            // Named only for a report: validation runs at every corner of the randomisation.
            if !x.is_finite() || matches!(entry, Plausible::In(r) if !r.contains(x)) {
                x.check(v, &format!("{name}[{i}]"), &entry);
            }
        }
    }
}

impl<const N: usize> Checked for [f64; N] {
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible) {
        self[..].check(v, name, plausible);
    }
}

impl Checked for Vec<f64> {
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible) {
        self[..].check(v, name, plausible);
    }
}

/// The table's own rules (finite, increasing breakpoints, ...), then the range of every entry
/// that passed them.
impl Checked for Table {
    fn check(&self, v: &mut Validator, name: &str, plausible: &Plausible) {
        self.validate(v, name);
        if let Plausible::Table { x, y } = plausible {
            for (axis, values, range) in [("x", &self.x, x), ("y", &self.y, y)] {
                for (i, &value) in values.iter().enumerate() {
                    if value.is_finite() && !range.contains(value) {
                        let entry = format!("{name}.{axis}[{i}]");
                        if !v.failed_here(&entry) {
                            v.fail(&entry, show(value), range.reason());
                        }
                    }
                }
            }
        }
    }
}

/// Flags and names take any value.
macro_rules! any_value {
    ($($t:ty),*) => {$(
        impl $crate::declare::Checked for $t {
            fn check(
                &self,
                _: &mut $crate::error::Validator,
                _: &str,
                _: &$crate::declare::Plausible,
            ) {
            }
        }
    )*};
}
any_value!(bool);
pub(crate) use any_value;

/// Declares a part's parameter struct as one table: per field its doc, type, default,
/// provenance and plausible values; optionally the part's relations between fields, checked
/// after every field is (`$s` the parameters, `$v` the [`Validator`] in the part's scope).
///
/// Generates the struct (`serde(default, deny_unknown_fields)`, serde names = field names),
/// `Default`, `FIELDS` and `check`.
macro_rules! parameters {
    (
        $(#[doc = $doc:literal])*
        pub struct $name:ident {
            $( $(#[doc = $fdoc:literal])* $field:ident: $ty:ty = $default:expr, $prov:literal, $plausible:expr; )*
        }
        $( relations($s:ident, $v:ident) $relations:block )?
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            $( $(#[doc = $fdoc])* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        impl $name {
            /// The declared fields, in file order.
            pub const FIELDS: &'static [$crate::declare::Field] = &[
                $( $crate::declare::Field {
                    name: stringify!($field),
                    provenance: $prov,
                    plausible: $plausible,
                }, )*
            ];

            /// Records in `v` (in this part's scope) every field that is not plausible, then
            /// every broken relation between fields.
            pub fn check(&self, v: &mut $crate::error::Validator) {
                let mut k = 0;
                $(
                    $crate::declare::Checked::check(&self.$field, v, stringify!($field), &Self::FIELDS[k].plausible);
                    k += 1;
                )*
                let _ = k;
                $( let ($s, $v) = (self, v); $relations )?
            }
        }
    };
}
pub(crate) use parameters;
