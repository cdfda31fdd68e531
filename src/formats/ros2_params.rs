//! Reading a ROS 2 parameter file (`--ros-args --params-file FILE`) for one node: the YAML
//! rcl reads, as far as a parameter file uses it (block mappings by indentation, scalars,
//! `#` comments, quoted keys), the entries whose key names the node (`/**`, `NAME`,
//! `/NS/NAME`, nested namespaces, `*` one part and `**` any), later ones over earlier ones.
//! Anchors, aliases, tags, several documents and flow mappings are refused by name. Every
//! key must be one of pushdrag's, its value of the key's ROS 2 type (a count an integer, a
//! length a double), in range.

use super::FileError;
use crate::model::{ParamKind, ParamSpec, ParamValue, Params};
use std::path::Path;

/// The largest parameter file read.
pub const MOST_BYTES: u64 = 1024 * 1024;
/// The deepest nesting of mappings read.
const MOST_DEPTH: usize = 32;

/// One `key: value` line: its indentation, key and value (empty: a mapping follows).
struct Line<'a> {
    number: usize,
    indent: usize,
    key: String,
    value: &'a str,
}

fn strip_comment(text: &str) -> &str {
    let mut quote = None;
    for (index, c) in text.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(open), c) if c == open => quote = None,
            (None, '#') if index == 0 || text[..index].ends_with([' ', '\t']) => {
                return &text[..index];
            }
            _ => {}
        }
    }
    text
}

fn unquote(text: &str) -> &str {
    let text = text.trim();
    for quote in ['"', '\''] {
        if let Some(inner) = text.strip_prefix(quote).and_then(|t| t.strip_suffix(quote)) {
            return inner;
        }
    }
    text
}

fn lines(text: &str) -> Result<Vec<Line<'_>>, String> {
    let mut out = Vec::new();
    let mut documents = 0;
    for (index, raw) in text.lines().enumerate() {
        let number = index + 1;
        let line = strip_comment(raw).trim_end();
        if line.trim().is_empty() {
            continue;
        }
        if line == "---" {
            documents += 1;
            if documents > 1 || !out.is_empty() {
                return Err(format!("line {number}: a second YAML document"));
            }
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        if line[..indent].contains('\t') {
            return Err(format!(
                "line {number}: a tab indents it (YAML indents with spaces)"
            ));
        }
        let body = line.trim_start();
        if body.starts_with(['&', '*', '!', '{', '-', '?', '|', '>']) {
            return Err(format!(
                "line {number}: `{}` (anchors, aliases, tags, lists and flow mappings are not \
                 part of a parameter file here)",
                body.chars().next().unwrap_or(' ')
            ));
        }
        let (key, value) = split_key(body)
            .ok_or_else(|| format!("line {number}: `{body}` is not `key: value`"))?;
        if value.starts_with(['&', '*', '!', '{', '|', '>']) {
            return Err(format!(
                "line {number}: `{value}` (anchors, aliases, tags, block scalars and flow \
                 mappings are not read)"
            ));
        }
        out.push(Line {
            number,
            indent,
            key: unquote(key).to_owned(),
            value,
        });
    }
    Ok(out)
}

/// `key: value` split at the first `: ` (or a final `:`) outside quotes.
fn split_key(body: &str) -> Option<(&str, &str)> {
    let mut quote = None;
    for (index, c) in body.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(open), c) if c == open => quote = None,
            (None, ':') => {
                let rest = &body[index + 1..];
                if rest.is_empty() || rest.starts_with(' ') {
                    return Some((&body[..index], rest.trim()));
                }
            }
            _ => {}
        }
    }
    None
}

/// The most parts a node name pattern of the file may have (`/a/b/**` is three).
const MOST_NAME_PARTS: usize = 64;

/// Whether node-name pattern `pattern` (parts; `*` one, `**` any number) matches `name`'s
/// parts: a table over (pattern, name) prefixes, so any pattern costs its parts times the
/// name's, never a backtracking search.
fn matches(pattern: &[&str], name: &[&str]) -> bool {
    // matched[j]: the pattern's parts so far match the name's first j parts.
    let mut matched = vec![false; name.len() + 1];
    matched[0] = true;
    for part in pattern {
        let mut next = vec![false; name.len() + 1];
        for j in 0..=name.len() {
            next[j] = match *part {
                "**" => matched[j] || (j > 0 && next[j - 1]),
                "*" => j > 0 && matched[j - 1],
                literal => j > 0 && matched[j - 1] && name[j - 1] == literal,
            };
        }
        matched = next;
    }
    matched[name.len()]
}

/// A parameter's value as the file types it.
fn typed_value(spec: &ParamSpec, text: &str) -> Result<ParamValue, String> {
    let text = unquote(text);
    let is_integer = text.parse::<i64>().is_ok();
    match spec.kind {
        ParamKind::Count { .. } if is_integer => {
            text.parse::<u32>().map(ParamValue::Count).map_err(|_| {
                format!(
                    "{} = {text} is out of range ({})",
                    spec.name(),
                    spec.range_text()
                )
            })
        }
        ParamKind::Count { .. } => Err(format!(
            "{}: `{text}` is not an integer (the parameter is an integer)",
            spec.name()
        )),
        ParamKind::Positive { .. } if is_integer => Err(format!(
            "{}: `{text}` is an integer, and the parameter is a double (write {text}.0)",
            spec.name()
        )),
        ParamKind::Positive { .. } => text
            .parse::<f64>()
            .map(ParamValue::Positive)
            .map_err(|_| format!("{}: `{text}` is not a number", spec.name())),
    }
}

/// The parameters file `text` sets for node `name` in `namespace`, over the defaults.
pub fn params_for_node(text: &str, name: &str, namespace: Option<&str>) -> Result<Params, String> {
    let lines = lines(text)?;
    let full: Vec<&str> = namespace
        .unwrap_or("")
        .split('/')
        .chain([name])
        .filter(|part| !part.is_empty())
        .collect();
    let mut params = Params::default();
    // The open mappings: their indentation and key.
    let mut open: Vec<(usize, String)> = Vec::new();
    for line in &lines {
        while open
            .last()
            .is_some_and(|(indent, _)| *indent >= line.indent)
        {
            open.pop();
        }
        if open.len() >= MOST_DEPTH {
            return Err(format!(
                "line {}: nested deeper than {MOST_DEPTH}",
                line.number
            ));
        }
        let Some(at) = open.iter().position(|(_, key)| key == "ros__parameters") else {
            if line.value.is_empty() {
                open.push((line.indent, line.key.clone()));
                continue;
            }
            return Err(format!(
                "line {}: `{}: {}` is outside any `ros__parameters`",
                line.number, line.key, line.value
            ));
        };
        let node_pattern: Vec<&str> = open[..at]
            .iter()
            .flat_map(|(_, key)| key.split('/'))
            .filter(|part| !part.is_empty())
            .collect();
        if node_pattern.len() > MOST_NAME_PARTS {
            return Err(format!(
                "line {}: a node name of {} parts (at most {MOST_NAME_PARTS} parts are read)",
                line.number,
                node_pattern.len()
            ));
        }
        // A relative name (`planner:`) is the node at the root, as rcl reads it.
        if !matches(&node_pattern, &full) {
            if line.value.is_empty() {
                open.push((line.indent, line.key.clone()));
            }
            continue;
        }
        let key: Vec<&str> = open[at + 1..]
            .iter()
            .map(|(_, key)| key.as_str())
            .chain([line.key.as_str()])
            .collect();
        let key = key.join(".");
        if line.value.is_empty() {
            open.push((line.indent, line.key.clone()));
            continue;
        }
        let spec = ParamSpec::find(&key).ok_or_else(|| {
            format!(
                "line {}: `{key}` is not a parameter of pushdrag",
                line.number
            )
        })?;
        let value =
            typed_value(spec, line.value).map_err(|e| format!("line {}: {e}", line.number))?;
        params
            .set_value(spec.key, value)
            .map_err(|e| format!("line {}: {e}", line.number))?;
    }
    Ok(params)
}

/// [`params_for_node`] of the file at `path` (at most [`MOST_BYTES`]).
pub fn read_params_file(
    path: &Path,
    name: &str,
    namespace: Option<&str>,
) -> Result<Params, FileError> {
    let text = super::read_text(path, MOST_BYTES)?;
    params_for_node(&text, name, namespace).map_err(|message| FileError::new(path, message))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_name_patterns_match_as_rcl_reads_them() {
        let name = ["robot1", "planner"];
        for (pattern, expected) in [
            (&["**"][..], true),
            (&["**", "planner"][..], true),
            (&["robot1", "*"][..], true),
            (&["*"][..], false),
            (&["robot1", "planner"][..], true),
            (&["**", "**", "robot1", "**", "planner", "**"][..], true),
            (&["planner"][..], false),
            (&["robot1", "**", "x"][..], false),
        ] {
            assert_eq!(matches(pattern, &name), expected, "{pattern:?}");
        }
        // Thousands of `**` cost their number times the name's parts, not a search.
        let stars = vec!["**"; 10_000];
        assert!(!matches(&[&stars[..], &["x"]].concat(), &name));
    }

    #[test]
    fn the_file_params_writes_reads_back() {
        let params = Params {
            t_h: 6,
            a_h: 0.031,
            ..Params::default()
        };
        let text = params.to_ros2_yaml("/**");
        assert_eq!(params_for_node(&text, "pushdrag", None), Ok(params.clone()));
        let text = params.to_ros2_yaml("planner");
        assert_eq!(params_for_node(&text, "planner", None), Ok(params));
    }

    #[test]
    fn only_entries_naming_the_node_apply_later_ones_winning() {
        let text = "\
/**:
  ros__parameters:
    t_h: 1
/robot1/planner:
  ros__parameters:
    t_h: 2
other:
  ros__parameters:
    t_h: 3
robot1:
  '*':
    ros__parameters:
      a_h: 0.04   # nested namespace and a wildcard
";
        let params = params_for_node(text, "planner", Some("/robot1")).expect("reads");
        assert_eq!((params.t_h, params.a_h), (2, 0.04));
        let params = params_for_node(text, "planner", None).expect("reads");
        assert_eq!((params.t_h, params.a_h), (1, Params::default().a_h));
    }

    #[test]
    fn wrong_types_unknown_keys_and_yaml_it_does_not_read_are_named_with_their_line() {
        let with =
            |body: &str| params_for_node(&format!("/**:\n  ros__parameters:\n{body}"), "n", None);
        assert_eq!(
            with("    a_h: 1\n"),
            Err(
                "line 3: a_h: `1` is an integer, and the parameter is a double (write 1.0)"
                    .to_owned()
            )
        );
        assert_eq!(
            with("    t_h: 0.5\n"),
            Err("line 3: t_h: `0.5` is not an integer (the parameter is an integer)".to_owned())
        );
        assert_eq!(
            with("    t_h: 9\n"),
            Err("line 3: t_h = 9 is out of range (0..=8)".to_owned())
        );
        assert_eq!(
            with("    nope: 1\n"),
            Err("line 3: `nope` is not a parameter of pushdrag".to_owned())
        );
        assert!(
            with("    t_h: *anchor\n")
                .expect_err("refused")
                .contains("aliases")
        );
        assert!(
            params_for_node("t_h: 4\n", "n", None)
                .expect_err("refused")
                .contains("outside")
        );
        assert!(with("\tt_h: 1\n").expect_err("refused").contains("tab"));
        let deep: String = (0..40)
            .map(|depth| format!("{}k{depth}:\n", " ".repeat(depth)))
            .collect();
        assert!(
            params_for_node(&deep, "n", None)
                .expect_err("refused")
                .contains("deeper")
        );
    }
}
