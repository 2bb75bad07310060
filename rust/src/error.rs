//! The crate's one error type. Every variant names the field or argument at fault, so a
//! Python user sees which keyword to fix and what range it allows.

use std::fmt;

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Bad input. Outcomes of a well-formed call (a collision, a failed solve) are statuses, not errors.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A configuration field is missing, unknown or outside its allowed range. `related`
    /// names the other fields of a cross-field constraint (either may be the one to change).
    InvalidConfig { field: String, message: String, related: Vec<String> },
    /// A call argument (an action, a seed, a state) is malformed or non-finite.
    InvalidArgument { argument: String, message: String },
    /// The call is not allowed in the object's current state (e.g. `step` before `reset`).
    InvalidState { message: String },
    /// An allocation failed; nothing was changed (Python: `MemoryError`).
    OutOfMemory { what: String, bytes: usize },
}

impl Error {
    /// A configuration error naming `field`.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidConfig { field: field.into(), message: message.into(), related: Vec::new() }
    }

    /// A configuration error naming `field` and the other fields of its constraint.
    pub fn config_with(field: &str, message: impl Into<String>, related: &[&str]) -> Self {
        Error::InvalidConfig {
            field: field.to_string(),
            message: message.into(),
            related: related.iter().map(|r| r.to_string()).collect(),
        }
    }

    /// The same error with every field name (`field` and `related`) passed through `rename`.
    pub fn rename_fields(self, rename: impl Fn(&str) -> String) -> Self {
        match self {
            Error::InvalidConfig { field, message, related } => Error::InvalidConfig {
                field: rename(&field),
                message,
                related: related.iter().map(|r| rename(r)).collect(),
            },
            other => other,
        }
    }

    /// An argument error naming `argument`.
    pub fn argument(argument: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidArgument { argument: argument.into(), message: message.into() }
    }

    /// A call made in the wrong state.
    pub fn state(message: impl Into<String>) -> Self {
        Error::InvalidState { message: message.into() }
    }

    /// An allocation of `bytes` for `what` that failed.
    pub fn out_of_memory(what: impl Into<String>, bytes: usize) -> Self {
        Error::OutOfMemory { what: what.into(), bytes }
    }

    /// This error as what is wrong inside `argument`: a restored snapshot whose `dt` is out
    /// of range is an error for `state` reading "invalid `state`: {context}: `dt` must be ...".
    pub fn inside(self, argument: &str, context: &str) -> Self {
        Error::argument(argument, format!("{context}: {}", self.told(" ")))
    }

    /// "`name`{separator}message" of a config or argument error, with the other settings of
    /// its constraint; a state error's message.
    fn told(&self, separator: &str) -> String {
        let (name, message, related): (&str, &str, &[String]) = match self {
            Error::InvalidConfig { field, message, related } => (field, message, related),
            Error::InvalidArgument { argument, message } => (argument, message, &[]),
            Error::InvalidState { message } => return message.clone(),
            Error::OutOfMemory { .. } => return self.to_string(),
        };
        let mut text = format!("`{name}`{separator}{message}");
        if !related.is_empty() {
            let names: Vec<String> = std::iter::once(name)
                .chain(related.iter().map(String::as_str))
                .map(|name| format!("`{name}`"))
                .collect();
            text += &format!(" (the settings: {})", names.join(", "));
        }
        text
    }
}

/// The field a config error names (for unit tests of validations).
#[cfg(test)]
pub(crate) fn field_of(result: Result<()>) -> String {
    match result {
        Err(Error::InvalidConfig { field, .. }) => field,
        other => panic!("expected a config error, got {other:?}"),
    }
}

/// Reserves room for `additional` more elements of `vec` (for `what`), or an
/// [`Error::OutOfMemory`] instead of the abort an infallible allocation ends in.
pub fn try_reserve<T>(vec: &mut Vec<T>, additional: usize, what: &str) -> Result<()> {
    vec.try_reserve(additional).map_err(|_| {
        let bytes = additional.saturating_add(vec.len()).saturating_mul(std::mem::size_of::<T>());
        Error::out_of_memory(what, bytes)
    })
}

/// `n` copies of `value` in a fallibly allocated vector (see [`try_reserve`]).
pub fn try_filled<T: Clone>(value: T, n: usize, what: &str) -> Result<Vec<T>> {
    let mut vec = Vec::new();
    vec.try_reserve_exact(n)
        .map_err(|_| Error::out_of_memory(what, n.saturating_mul(std::mem::size_of::<T>())))?;
    vec.resize(n, value);
    Ok(vec)
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidState { message } => write!(f, "{message}"),
            Error::OutOfMemory { what, bytes } => {
                write!(f, "out of memory: cannot allocate {bytes} bytes for {what}")
            }
            _ => write!(f, "invalid {}", self.told(": ")),
        }
    }
}

impl std::error::Error for Error {}

/// A number as a message prints it: Rust's shortest round-trip form (`0.05`, `12.5`); beyond
/// 1e6 or below 1e-4 in magnitude the shorter of that and `e` notation (`5e-324`, `1e12`,
/// `4294967295`, never hundreds of digits). The one way an error (or a range) writes a float.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

/// `x` printed readably (see [`Num`]).
pub fn num(x: f64) -> Num {
    Num(x)
}

/// `x` rounded to `digits` significant digits, printed as [`Num`] (`0.1235` for 0.123456
/// and 4): for a computed number, where every digit is not meaningful.
pub fn num_to(x: f64, digits: usize) -> Num {
    let digits = digits.max(1);
    match format!("{x:.*e}", digits - 1).parse() {
        Ok(rounded) if x.is_finite() => Num(rounded),
        _ => Num(x),
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let magnitude = x.abs();
        if !x.is_finite() || x == 0.0 || (1e-4..1e6).contains(&magnitude) {
            return write!(f, "{x}");
        }
        // Beyond, the shorter of the two forms: `1e12`, but a whole `4294967295` in full.
        let (plain, scientific) = (format!("{x}"), format!("{x:e}"));
        f.write_str(if plain.len() <= scientific.len() { &plain } else { &scientific })
    }
}

/// Numbers printed as a list, `[1, 2.5]`, each as [`Num`].
pub struct Nums<'a>(pub &'a [f64]);

impl fmt::Display for Nums<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[")?;
        for (i, x) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, ", ")?;
            }
            write!(f, "{}", Num(*x))?;
        }
        write!(f, "]")
    }
}

/// An allowed interval of a number, with open or closed ends: the one statement of a
/// field's range, used by its validation and reported by `fishenv.config_keys()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
    /// Whether `low` itself is allowed.
    pub low_inclusive: bool,
    /// Whether `high` itself is allowed.
    pub high_inclusive: bool,
}

impl Range {
    /// [low, high].
    pub const fn closed(low: f64, high: f64) -> Self {
        Range { low, high, low_inclusive: true, high_inclusive: true }
    }

    /// (low, high].
    pub const fn open_closed(low: f64, high: f64) -> Self {
        Range { low, high, low_inclusive: false, high_inclusive: true }
    }

    /// Whether `value` is finite and inside.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite()
            && (value > self.low || (self.low_inclusive && value == self.low))
            && (value < self.high || (self.high_inclusive && value == self.high))
    }

    /// Checks `value`, naming `field` and the range (with `unit`) otherwise.
    pub fn check(&self, field: &str, value: f64, unit: &str) -> Result<()> {
        if self.contains(value) {
            return Ok(());
        }
        let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
        Err(Error::config(
            field,
            format!("must be a finite number in {self}{unit}, got {}", num(value)),
        ))
    }

    /// Checks an integer `value`, naming `field` and the range otherwise.
    pub fn check_integer(&self, field: &str, value: usize) -> Result<()> {
        if self.contains(value as f64) {
            return Ok(());
        }
        Err(Error::config(field, format!("must be an integer in {self}, got {value}")))
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.low_inclusive { '[' } else { '(' };
        let close = if self.high_inclusive { ']' } else { ')' };
        write!(f, "{open}{}, {}{close}", num(self.low), num(self.high))
    }
}

/// Checks that `value` is finite and inside `[lo, hi]`, naming `field` otherwise.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    Range::closed(lo, hi).check(field, value, unit)
}

/// Checks that `value` is finite and strictly positive (at most `hi`), naming `field` otherwise.
pub fn check_positive(field: &str, value: f64, hi: f64, unit: &str) -> Result<()> {
    Range::open_closed(0.0, hi).check(field, value, unit)
}
