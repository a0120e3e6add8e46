//! Mutations that keep the syntax: a TOML or JSON seed is parsed, one to three of its values
//! are changed, and it is written back, so that the case gets past the parser and exercises
//! the validation behind it (byte mutations mostly stop at a syntax error).
//!
//! A chosen value is replaced by an edge case of another or the same type (0, −1, ±2⁶³, 10⁹,
//! NaN, ±inf, ±10³⁰⁸, 10⁻³²⁰, angles of 90° and 180°, empty and odd strings, empty or long
//! arrays, an empty table), removed (a missing key), or copied under an unknown key.

use crate::mutate::Rng;

const STRINGS: &[&str] = &["", " ", "x", "/", "..", "\u{0}", "é", "nan", "eros", "z"];
const FLOATS: &[f64] = &[
    0.0,
    -0.0,
    -1.0,
    1e-320,
    1e308,
    -1e308,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    90.0,
    180.0,
    179.9999999,
    1e-12,
    0.5,
    1.0,
    1e12,
];
const INTEGERS: &[i64] = &[
    0,
    -1,
    1,
    2,
    9,
    10,
    16,
    17,
    255,
    256,
    65_536,
    65_537,
    1_000_000_000,
    4_294_967_296,
    i64::MAX,
    i64::MIN,
];

/// A TOML case from TOML seed text, or `None` when the seed does not parse.
pub fn mutate_toml(rng: &mut Rng, text: &str) -> Option<Vec<u8>> {
    let mut value: toml::Value = toml::from_str::<toml::Table>(text).ok()?.into();
    edit_a_few(
        rng,
        &mut value,
        |v, paths| toml_paths(v, &mut Vec::new(), paths),
        |rng, v, path| edit_toml(rng, v, path),
    );
    toml::to_string(&value).ok().map(String::into_bytes)
}

/// Edits `value` one to three times (`edit`), each time at a path picked afresh among those
/// `paths_of` lists; stops early when there is none.
fn edit_a_few<V, P: Clone>(
    rng: &mut Rng,
    value: &mut V,
    paths_of: impl Fn(&V, &mut Vec<P>),
    edit: impl Fn(&mut Rng, &mut V, &P),
) {
    for _ in 0..1 + rng.below(3) {
        let mut paths = Vec::new();
        paths_of(value, &mut paths);
        if paths.is_empty() {
            break;
        }
        let path = rng.pick(&paths).clone();
        edit(rng, value, &path);
    }
}

fn toml_paths(v: &toml::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    if !at.is_empty() {
        out.push(at.clone());
    }
    match v {
        toml::Value::Table(t) => {
            for (k, child) in t {
                at.push(k.clone());
                toml_paths(child, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                at.push(format!("#{i}"));
                toml_paths(child, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn toml_child<'a>(v: &'a mut toml::Value, key: &str) -> Option<&'a mut toml::Value> {
    match (v, key.strip_prefix('#')) {
        (toml::Value::Array(a), Some(i)) => a.get_mut(i.parse::<usize>().ok()?),
        (toml::Value::Table(t), None) => t.get_mut(key),
        _ => None,
    }
}

fn toml_leaf(rng: &mut Rng) -> toml::Value {
    match rng.below(6) {
        0 => toml::Value::String(rng.pick(STRINGS).to_string()),
        1 | 2 => toml::Value::Float(*rng.pick(FLOATS)),
        3 | 4 => toml::Value::Integer(*rng.pick(INTEGERS)),
        _ => match rng.below(4) {
            0 => toml::Value::Array(Vec::new()),
            1 => toml::Value::Table(toml::Table::new()),
            2 => toml::Value::Boolean(rng.one_in(2)),
            _ => toml::Value::Array(
                (0..rng.below(6))
                    .map(|_| toml::Value::Float(*rng.pick(FLOATS)))
                    .collect(),
            ),
        },
    }
}

fn edit_toml(rng: &mut Rng, root: &mut toml::Value, path: &[String]) {
    let (last, parents) = path.split_last().expect("paths are not empty");
    let mut parent = root;
    for key in parents {
        match toml_child(parent, key) {
            Some(next) => parent = next,
            None => return,
        }
    }
    match rng.below(6) {
        0 => match (&mut *parent, last.strip_prefix('#')) {
            (toml::Value::Table(t), None) => {
                t.remove(last);
            }
            (toml::Value::Array(a), Some(i)) => {
                if let Ok(i) = i.parse::<usize>()
                    && i < a.len()
                {
                    a.remove(i);
                }
            }
            _ => {}
        },
        1 => {
            if let Some(v) = toml_child(parent, last).map(|v| v.clone())
                && let toml::Value::Table(t) = parent
            {
                t.insert(format!("{last}_unknown"), v);
            }
        }
        _ => {
            let leaf = toml_leaf(rng);
            if let Some(v) = toml_child(parent, last) {
                *v = leaf;
            }
        }
    }
}

/// A JSON case from JSON seed text, or `None` when the seed does not parse.
pub fn mutate_json(rng: &mut Rng, text: &str) -> Option<Vec<u8>> {
    let mut value: serde_json::Value = serde_json::from_str(text).ok()?;
    edit_a_few(
        rng,
        &mut value,
        |v, paths| json_paths(v, &mut String::new(), paths),
        |rng, v, path: &String| {
            if let Some(v) = v.pointer_mut(path) {
                *v = json_leaf(rng);
            }
        },
    );
    let mut text = serde_json::to_string_pretty(&value).ok()?;
    if rng.one_in(4) {
        text = text.replace("\"1e999\"", "1e999");
    }
    Some(text.into_bytes())
}

fn json_leaf(rng: &mut Rng) -> serde_json::Value {
    match rng.below(5) {
        0 => serde_json::Value::String(rng.pick(STRINGS).to_string()),
        1 => serde_json::json!(*rng.pick(INTEGERS)),
        2 => serde_json::Value::Null,
        3 => serde_json::json!([]),
        _ => {
            let f = *rng.pick(FLOATS);
            // JSON has no NaN or infinity: write the overflowing literal instead.
            if f.is_finite() {
                serde_json::json!(f)
            } else {
                serde_json::json!("1e999")
            }
        }
    }
}

fn json_paths(v: &serde_json::Value, at: &mut String, out: &mut Vec<String>) {
    if !at.is_empty() {
        out.push(at.clone());
    }
    let n = at.len();
    match v {
        serde_json::Value::Object(m) => {
            for (k, child) in m {
                at.push('/');
                at.push_str(&k.replace('~', "~0").replace('/', "~1"));
                json_paths(child, at, out);
                at.truncate(n);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                at.push_str(&format!("/{i}"));
                json_paths(child, at, out);
                at.truncate(n);
            }
        }
        _ => {}
    }
}
