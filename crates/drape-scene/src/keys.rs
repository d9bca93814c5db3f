//! Reading and setting one scene key by its dotted path (`cloth.resolution`,
//! `collider[0].radius`), with the same validation as a scene file: what the Python package's
//! `Scene.set` and `Simulation.set` use.

use crate::error::SceneError;
use crate::{Scene, SceneErrors};

impl Scene {
    /// The value at dotted `key`, as the scene file would write it; `None` when the key is
    /// unset (an optional key such as `cloth.mass`) or does not apply to the cloth's shape.
    pub fn get(&self, key: &str) -> Option<toml::Value> {
        let table = self.to_toml().parse::<toml::Table>().ok()?;
        let mut value = &toml::Value::Table(table);
        for part in key.split('.') {
            let (name, index) = split_index(part)?;
            value = value.as_table()?.get(name)?;
            if let Some(i) = index {
                value = value.as_array()?.get(i)?;
            }
        }
        Some(value.clone())
    }

    /// This scene with the value at dotted `key` replaced by `value` (missing tables are
    /// created), checked exactly as the same scene written to a file would be. Errors name
    /// `origin` and the key, not a line: the edited text exists only here.
    pub fn with_key(&self, key: &str, value: toml::Value, origin: &str) -> Result<Scene, SceneErrors> {
        let fail = |message: String| SceneErrors(vec![key_error(origin, key, message)]);
        let mut table = self.to_toml().parse::<toml::Table>().ok().ok_or_else(|| fail("the scene cannot be edited".into()))?;
        let mut parts: Vec<&str> = key.split('.').collect();
        let last = parts.pop().filter(|p| !p.is_empty()).ok_or_else(|| fail("a key is a dotted path such as cloth.mass".into()))?;
        let mut here = &mut table;
        for part in parts {
            let (name, index) = split_index(part).ok_or_else(|| fail(format!("{part:?} is not a key (expected name or name[index])")))?;
            let entry = here.entry(name.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let entry = match index {
                Some(i) => {
                    let items = entry.as_array_mut().ok_or_else(|| fail(format!("`{name}` is not an array of tables")))?;
                    let count = items.len();
                    items.get_mut(i).ok_or_else(|| fail(format!("`{name}` has {count} entries; index {i} is out of range")))?
                }
                None => entry,
            };
            here = entry.as_table_mut().ok_or_else(|| fail(format!("`{part}` is a value, not a table")))?;
        }
        here.insert(last.to_string(), value);
        let text = toml::to_string(&table).map_err(|e| fail(format!("cannot be written as TOML: {e}")))?;
        Scene::parse(&text, origin).map_err(|errors| SceneErrors(errors.0.into_iter().map(without_position).collect()))
    }
}

/// `name` or `name[index]`.
fn split_index(part: &str) -> Option<(&str, Option<usize>)> {
    match part.split_once('[') {
        Some((name, rest)) => Some((name, Some(rest.strip_suffix(']')?.parse().ok()?))),
        None => Some((part, None)),
    }
}

fn key_error(origin: &str, key: &str, message: String) -> SceneError {
    SceneError { file: origin.to_string(), line: None, column: None, key: Some(key.to_string()), message }
}

/// Lines and columns of the re-written text mean nothing to the user.
fn without_position(error: SceneError) -> SceneError {
    SceneError { line: None, column: None, ..error }
}

#[cfg(test)]
mod tests {
    use crate::{DEFAULT_SCENE, Scene};

    fn scene() -> Scene {
        Scene::parse(DEFAULT_SCENE, "<built-in>").unwrap()
    }

    #[test]
    fn a_set_key_reads_back_and_changes_only_itself() {
        let before = scene();
        let after = before.with_key("cloth.resolution", toml::Value::try_from([12u64, 9]).unwrap(), "<test>").unwrap();
        assert_eq!(after.cloth.resolution, [12, 9]);
        assert_eq!(after.get("cloth.resolution"), Some(toml::Value::try_from([12u64, 9]).unwrap()));
        let mut expected = before.clone();
        expected.cloth.resolution = [12, 9];
        assert_eq!(after, expected);
    }

    #[test]
    fn optional_keys_and_new_tables_are_created() {
        let after = scene().with_key("cloth.mass", toml::Value::Float(0.5), "<test>").unwrap();
        assert_eq!(after.cloth.mass, Some(0.5));
        let after = scene().with_key("springs.bending.stiffness", toml::Value::Float(3.0), "<test>").unwrap();
        assert_eq!(after.get("springs.bending.stiffness"), Some(toml::Value::Float(3.0)));
    }

    #[test]
    fn out_of_range_values_fail_as_in_a_file_naming_the_key() {
        let errors = scene().with_key("cloth.mass", toml::Value::Float(-1.0), "scene.toml").unwrap_err();
        let text = errors.to_string();
        assert!(text.starts_with("scene.toml: `cloth.mass`: must be greater than 0"), "{text}");
        assert_eq!(errors.0[0].line, None);
    }

    #[test]
    fn unknown_keys_and_wrong_types_fail() {
        let unknown = scene().with_key("cloth.colour", toml::Value::Float(1.0), "<test>").unwrap_err().to_string();
        assert!(unknown.contains("unknown field `colour`"), "{unknown}");
        let wrong = scene().with_key("cloth.resolution", toml::Value::String("big".into()), "<test>").unwrap_err().to_string();
        assert!(wrong.contains("cloth.resolution"), "{wrong}");
        let through_value = scene().with_key("name.first", toml::Value::Float(1.0), "<test>").unwrap_err().to_string();
        assert!(through_value.contains("is a value, not a table"), "{through_value}");
        let index = scene().with_key("collider[3].radius", toml::Value::Float(1.0), "<test>").unwrap_err().to_string();
        assert!(index.contains("collider"), "{index}");
    }

    #[test]
    fn keys_of_another_shape_are_refused() {
        let text = scene().with_key("cloth.segments", toml::Value::Integer(10), "<test>").unwrap_err().to_string();
        assert!(text.contains("applies only to shape"), "{text}");
        assert_eq!(scene().get("cloth.segments"), None);
    }
}
