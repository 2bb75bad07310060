//! Keyword arguments from Python onto [`ScenarioConfig`], through the core's keyword table
//! ([`crate::scenario::keywords`]): this module only converts Python values by each keyword's kind (a
//! wrong type is a `TypeError` naming it); unknown and out-of-range keywords are the core's
//! errors (`ValueError`).

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyByteArray, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString};

use super::errors::type_name;
use crate::error::Range;
use crate::scenario::keywords::{self, KEYWORDS};
use crate::scenario::ScenarioConfig;
use crate::schema::Keyword;
use crate::schema::{Component, Kind, ObstacleItem, Value};
use crate::water::{CurrentSpec, Param};

/// Every scenario keyword: name -> {kind, unit, default, doc, and for numbers low, high,
/// low_inclusive, high_inclusive; choices for names}. Defaults are those of `preset` if
/// given, else of Track (RandomTrack for the random-track keywords).
#[pyfunction]
#[pyo3(signature = (preset = None))]
pub(crate) fn config_keys<'py>(
    py: Python<'py>,
    preset: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    super::errors::guard(|| {
        let preset = preset
            .map(ScenarioConfig::preset)
            .transpose()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        match preset {
            // Only what that preset takes (no random-track keywords on a fixed path).
            Some(preset) => {
                let table: Vec<Keyword<ScenarioConfig>> =
                    KEYWORDS.iter().filter(|k| k.applies_to(&preset)).copied().collect();
                describe_keywords(py, &table, |k| k.default_in(Some(&preset)))
            }
            None => describe_keywords(py, KEYWORDS, |k| k.default_in(None)),
        }
    })
}

/// The current kinds of the `current` keyword ([`CurrentSpec::KINDS`], the registry), in
/// order: each a dict of `kind`, `doc` (its field) and `params`, a list of dicts of `name`,
/// `unit`, `low`, `high` and `len` (1, or 2 for a position [x, y]).
#[pyfunction]
pub(crate) fn current_kinds(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    super::errors::guard(|| {
        CurrentSpec::KINDS
            .iter()
            .map(|(kind, params, doc)| {
                let d = PyDict::new(py);
                d.set_item("kind", *kind)?;
                d.set_item("doc", *doc)?;
                let list = params
                    .iter()
                    .map(|p| {
                        let e = PyDict::new(py);
                        e.set_item("name", p.name)?;
                        e.set_item("unit", p.unit)?;
                        e.set_item("low", p.range.low)?;
                        e.set_item("high", p.range.high)?;
                        e.set_item("len", p.len)?;
                        Ok(e)
                    })
                    .collect::<PyResult<Vec<_>>>()?;
                d.set_item("params", list)?;
                Ok(d)
            })
            .collect()
    })
}

/// The registered presets ([`crate::scenario::PRESETS`]), in order: each a dict of `name`,
/// `id` (`fishenv/{name}-v{version}`), `version`, `dt` (s), `max_acceleration` (m/s²) and
/// the docs' `reference`, `start` and `obstacles`.
#[pyfunction]
pub(crate) fn presets(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    super::errors::guard(|| {
        crate::scenario::PRESETS
            .iter()
            .map(|p| {
                let d = PyDict::new(py);
                let config = (p.build)();
                d.set_item("name", p.name)?;
                d.set_item("id", p.id())?;
                d.set_item("version", p.version)?;
                d.set_item("dt", config.dt)?;
                d.set_item("max_acceleration", config.max_acceleration)?;
                d.set_item("reference", p.reference)?;
                d.set_item("start", p.start)?;
                d.set_item("obstacles", p.obstacles)?;
                Ok(d)
            })
            .collect()
    })
}

/// Every keyword of `table`: name -> {kind, unit, default, doc, and for numbers low, high,
/// low_inclusive, high_inclusive; choices for names}.
pub(crate) fn describe_keywords<'py, C>(
    py: Python<'py>,
    table: &[Keyword<C>],
    default: impl Fn(&Keyword<C>) -> Value,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for k in table {
        let d = PyDict::new(py);
        d.set_item("kind", k.kind.name())?;
        d.set_item("unit", k.unit)?;
        d.set_item("default", value_to_py(py, k, default(k))?)?;
        d.set_item("doc", k.doc)?;
        if let Some(r) = k.kind.range() {
            d.set_item("low", r.low)?;
            d.set_item("high", r.high)?;
            d.set_item("low_inclusive", r.low_inclusive)?;
            d.set_item("high_inclusive", r.high_inclusive)?;
        }
        if let Kind::Choice(names) = k.kind {
            d.set_item("choices", names.to_vec())?;
        }
        if let Kind::Params { len, .. } = k.kind {
            d.set_item("len", len)?;
        }
        out.set_item(k.name, d)?;
    }
    Ok(out)
}

/// A keyword's value as plain Python data (JSON-serialisable: lists, not tuples).
pub(crate) fn value_to_py<'py, C>(
    py: Python<'py>,
    keyword: &Keyword<C>,
    value: Value,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::None => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, b).to_owned().into_any(),
        Value::Int(i) => i.into_pyobject(py)?.into_any(),
        Value::Real(x) => x.into_pyobject(py)?.into_any(),
        Value::Str(s) => s.into_pyobject(py)?.into_any(),
        Value::Reals(v) if matches!(keyword.kind, Kind::Pair { integer: true, .. }) => {
            let ints: Vec<i64> = v.iter().map(|x| *x as i64).collect();
            PyList::new(py, ints)?.into_any()
        }
        Value::Reals(v) => PyList::new(py, v)?.into_any(),
        Value::Rows(rows) => PyList::new(py, rows)?.into_any(),
        Value::Param(p) => param_to_py(py, p)?,
        Value::Params(ps) => {
            let items = ps.into_iter().map(|p| param_to_py(py, p)).collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Obstacles(items) => {
            let list = PyList::empty(py);
            for item in items {
                match item {
                    ObstacleItem::Row(row) => list.append(PyList::new(py, row)?)?,
                    ObstacleItem::Dict(entries) => {
                        let d = PyDict::new(py);
                        for (name, v) in entries {
                            d.set_item(name, value_to_py(py, keyword, v)?)?;
                        }
                        list.append(d)?;
                    }
                }
            }
            list.into_any()
        }
        Value::Components(components) => {
            let list = PyList::empty(py);
            for (kind, params) in components {
                let d = PyDict::new(py);
                d.set_item("kind", kind)?;
                for (name, values) in params {
                    let item = match values.as_slice() {
                        [one] if !CurrentSpec::is_position(&name) => param_to_py(py, *one)?,
                        many => {
                            let items = many
                                .iter()
                                .map(|p| param_to_py(py, *p))
                                .collect::<PyResult<Vec<_>>>()?;
                            PyList::new(py, items)?.into_any()
                        }
                    };
                    d.set_item(name, item)?;
                }
                list.append(d)?;
            }
            list.into_any()
        }
    })
}

/// A number (fixed) or [low, high] (drawn at reset).
fn param_to_py(py: Python<'_>, p: Param) -> PyResult<Bound<'_, PyAny>> {
    Ok(match p {
        Param::Fixed(x) => x.into_pyobject(py)?.into_any(),
        Param::Uniform(low, high) => PyList::new(py, [low, high])?.into_any(),
    })
}

/// The complete configuration of `config` as a dict keyword -> value.
pub(crate) fn config_to_py<'py>(
    py: Python<'py>,
    config: &ScenarioConfig,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in crate::scenario::describe(config) {
        let keyword = keywords::find(name).expect("described keywords exist");
        d.set_item(name, value_to_py(py, keyword, value)?)?;
    }
    Ok(d)
}

fn type_error(key: &str, expected: &str, value: &Bound<'_, PyAny>) -> PyErr {
    PyTypeError::new_err(format!("`{key}` must be {expected}, got {}", type_name(value)))
}

/// numpy's kind letter of a numpy scalar or 0-d array ('f' float, 'i'/'u' integer, 'c'
/// complex, 'b' bool, ...); `None` for anything without a numpy dtype.
pub(crate) fn numpy_kind(value: &Bound<'_, PyAny>) -> Option<char> {
    let kind = value.getattr("dtype").ok()?.getattr("kind").ok()?;
    kind.extract::<String>().ok()?.chars().next()
}

/// A Python or numpy real number: float or int, not bool and not complex (whose `__float__`
/// would drop the imaginary part).
fn is_real(value: &Bound<'_, PyAny>) -> bool {
    if value.is_instance_of::<PyBool>() {
        return false;
    }
    value.is_instance_of::<PyFloat>()
        || value.is_instance_of::<PyInt>()
        || matches!(numpy_kind(value), Some('f' | 'i' | 'u'))
}

fn real(key: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    if !is_real(value) {
        return Err(type_error(key, "a real number", value));
    }
    value.extract::<f64>().map_err(|_| type_error(key, "a real number", value))
}

/// A Python int or a numpy integer (not bool); one beyond i64 is out of `range`.
fn integer(key: &str, value: &Bound<'_, PyAny>, range: Range) -> PyResult<i64> {
    let int = value.is_instance_of::<PyInt>() || matches!(numpy_kind(value), Some('i' | 'u'));
    if value.is_instance_of::<PyBool>() || !int {
        return Err(type_error(key, "an int", value));
    }
    value.extract::<i64>().map_err(|_| {
        PyValueError::new_err(format!(
            "invalid `{key}`: must be an integer in {range}, got {}",
            value.str().map_or_else(|_| "an integer out of range".into(), |s| s.to_string())
        ))
    })
}

/// Iterable but no sequence of numbers: text, bytes (iterated as small ints) and mappings.
fn is_text_or_mapping(value: &Bound<'_, PyAny>) -> bool {
    value.is_instance_of::<PyString>()
        || value.is_instance_of::<PyBytes>()
        || value.is_instance_of::<PyByteArray>()
        || value.is_instance_of::<PyDict>()
}

/// A sequence of sequences of `width` reals (waypoints, obstacles, pairs).
fn rows(key: &str, value: &Bound<'_, PyAny>, width: usize) -> PyResult<Vec<Vec<f64>>> {
    let expected = format!("a sequence of {width}-element sequences of numbers");
    if is_text_or_mapping(value) {
        return Err(type_error(key, &expected, value));
    }
    let mut out = Vec::new();
    for (i, row) in value.try_iter().map_err(|_| type_error(key, &expected, value))?.enumerate() {
        let row = row?;
        out.push(vector(&format!("{key}[{i}]"), &row, Some(width))?);
    }
    Ok(out)
}

/// A sequence of reals, of length `width` if given.
fn vector(key: &str, value: &Bound<'_, PyAny>, width: Option<usize>) -> PyResult<Vec<f64>> {
    if is_text_or_mapping(value) {
        return Err(type_error(key, "a sequence of numbers", value));
    }
    let iter = value.try_iter().map_err(|_| type_error(key, "a sequence of numbers", value))?;
    let mut out = Vec::new();
    for (i, item) in iter.enumerate() {
        out.push(real(&format!("{key}[{i}]"), &item?)?);
    }
    if let Some(w) = width {
        if out.len() != w {
            return Err(PyValueError::new_err(format!(
                "invalid `{key}`: must have {w} elements, got {}",
                out.len()
            )));
        }
    }
    Ok(out)
}

/// A number (fixed) or a `[low, high]` pair (drawn at each reset).
fn param(key: &str, value: &Bound<'_, PyAny>) -> PyResult<Param> {
    if is_real(value) {
        return Ok(Param::Fixed(real(key, value)?));
    }
    if is_text_or_mapping(value) || value.try_iter().is_err() {
        return Err(type_error(key, "a number or [low, high]", value));
    }
    let pair = vector(key, value, Some(2))?;
    Ok(Param::Uniform(pair[0], pair[1]))
}

/// `len` numbers or ranges (any length if `None`).
fn params(key: &str, value: &Bound<'_, PyAny>, len: Option<usize>) -> PyResult<Vec<Param>> {
    let expected = "a sequence of numbers or [low, high] pairs";
    if is_text_or_mapping(value) {
        return Err(type_error(key, expected, value));
    }
    let mut out = Vec::new();
    for (i, item) in value.try_iter().map_err(|_| type_error(key, expected, value))?.enumerate() {
        out.push(param(&format!("{key}[{i}]"), &item?)?);
    }
    if let Some(w) = len {
        if out.len() != w {
            return Err(PyValueError::new_err(format!(
                "invalid `{key}`: must have {w} elements, got {}",
                out.len()
            )));
        }
    }
    Ok(out)
}

/// A list of dicts, each with a str `kind` and numbers (or ranges; positions as [x, y]).
fn components(key: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<Component>> {
    let expected = "a list of dicts";
    if value.is_instance_of::<PyString>() || value.is_instance_of::<PyDict>() {
        return Err(type_error(key, expected, value));
    }
    let mut out = Vec::new();
    for (i, item) in value.try_iter().map_err(|_| type_error(key, expected, value))?.enumerate() {
        let item = item?;
        let field = format!("{key}[{i}]");
        let dict = item.cast::<PyDict>().map_err(|_| type_error(&field, "a dict", &item))?;
        let mut kind = None;
        let mut entries = Vec::new();
        for (name, v) in string_keyed(&field, dict)? {
            let at = format!("{field}.{name}");
            if name == "kind" {
                kind = Some(v.extract::<String>().map_err(|_| type_error(&at, "a str", &v))?);
            } else if CurrentSpec::is_position(&name) {
                entries.push((name, params(&at, &v, Some(2))?));
            } else {
                entries.push((name, vec![param(&at, &v)?]));
            }
        }
        let kind = kind.ok_or_else(|| {
            PyValueError::new_err(format!(
                "invalid `{field}.kind`: each component needs a \"kind\": \"uniform\", \
                 \"vortex\", \"shear\" or \"gauss_markov\""
            ))
        })?;
        out.push((kind, entries));
    }
    Ok(out)
}

/// The items of the dict `field`, whose keys must be strings (else a `TypeError` naming it).
fn string_keyed<'py>(
    field: &str,
    dict: &Bound<'py, PyDict>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    dict.iter()
        .map(|(name, v)| {
            let name = name
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("`{field}`'s keys must be strings")))?;
            Ok((name, v))
        })
        .collect()
}

/// The `obstacles` list: each item a dict (its entries converted by shape, read by the
/// core's [`ObstacleItem::parse`]) or a row of 3 numbers.
fn obstacles(key: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<ObstacleItem>> {
    let expected = "a list of (x, y, radius) rows or dicts";
    if is_text_or_mapping(value) {
        return Err(type_error(key, expected, value));
    }
    let mut out = Vec::new();
    for (i, item) in value.try_iter().map_err(|_| type_error(key, expected, value))?.enumerate() {
        let item = item?;
        let field = format!("{key}[{i}]");
        let Ok(dict) = item.cast::<PyDict>() else {
            out.push(ObstacleItem::Row(vector(&field, &item, Some(3))?));
            continue;
        };
        let mut entries = Vec::new();
        for (name, v) in string_keyed(&field, dict)? {
            let at = format!("{field}.{name}");
            let entry = if v.is_instance_of::<PyBool>() || name == "loop" {
                Value::Bool(boolean(&at, &v)?)
            } else if is_real(&v) {
                Value::Real(real(&at, &v)?)
            } else if name == "waypoints" {
                Value::Rows(rows(&at, &v, 2)?)
            } else {
                Value::Reals(vector(&at, &v, None)?)
            };
            entries.push((name, entry));
        }
        out.push(ObstacleItem::Dict(entries));
    }
    Ok(out)
}

fn boolean(key: &str, value: &Bound<'_, PyAny>) -> PyResult<bool> {
    if value.is_instance_of::<PyBool>() {
        return value.extract::<bool>();
    }
    // numpy.bool_ scalars.
    if value.hasattr("dtype").unwrap_or(false) && type_name(value).starts_with("bool") {
        return value.is_truthy();
    }
    Err(type_error(key, "a bool", value))
}

/// A Python value as the keyword's [`Value`]; a wrong Python type is a `TypeError` naming it.
pub(crate) fn value_of<C>(keyword: &Keyword<C>, value: &Bound<'_, PyAny>) -> PyResult<Value> {
    let key = keyword.name;
    Ok(match keyword.kind {
        Kind::OptionalReal(_)
        | Kind::OptionalInt(_)
        | Kind::OptionalVector { .. }
        | Kind::OptionalParam(_)
            if value.is_none() =>
        {
            Value::None
        }
        Kind::Real(_) | Kind::OptionalReal(_) => Value::Real(real(key, value)?),
        Kind::Int(range) | Kind::OptionalInt(range) => Value::Int(integer(key, value, range)?),
        Kind::Bool => Value::Bool(boolean(key, value)?),
        Kind::Choice(_) => {
            Value::Str(value.extract().map_err(|_| type_error(key, "a str", value))?)
        }
        Kind::Rows { width } => Value::Rows(rows(key, value, width)?),
        Kind::OptionalVector { len } => Value::Reals(vector(key, value, Some(len))?),
        Kind::Pair { .. } => Value::Reals(vector(key, value, Some(2))?),
        Kind::Param(_) | Kind::OptionalParam(_) => Value::Param(param(key, value)?),
        Kind::Params { len, .. } => Value::Params(params(key, value, Some(len))?),
        Kind::Components => Value::Components(components(key, value)?),
        Kind::Obstacles => Value::Obstacles(obstacles(key, value)?),
    })
}

/// The preset `preset` with `overrides` applied (not yet validated: `FishEnv::new` does that).
pub(crate) fn scenario_config(
    preset: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<ScenarioConfig> {
    let mut config =
        ScenarioConfig::preset(preset).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut values = Vec::new();
    for (key, value) in overrides.into_iter().flat_map(|o| o.iter()) {
        let key: String =
            key.extract().map_err(|_| PyTypeError::new_err("keyword names must be strings"))?;
        let keyword = keywords::find(&key)
            .ok_or_else(|| PyValueError::new_err(keywords::unknown(&key).to_string()))?;
        values.push((key, value_of(keyword, &value)?));
    }
    crate::scenario::apply(&mut config, values)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(config)
}
