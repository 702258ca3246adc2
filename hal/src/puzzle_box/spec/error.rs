//! Why a box file could not be loaded.

use std::path::PathBuf;

use thiserror::Error;

/// Why a box file could not be loaded.
#[derive(Debug, Error)]
pub enum BoxLoadError {
    /// The file could not be read.
    #[error("cannot read box file `{}`: {source}", .path.display())]
    Io {
        /// The path given.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not TOML, a missing key, a wrong type, or an unknown key.
    #[error(
        "box file `{origin}` is not a valid box description (see hal/boxes/README.md): {source}"
    )]
    Toml {
        /// The path, or `<string>`.
        origin: String,
        /// The TOML error, with line and column.
        source: toml::de::Error,
    },
    /// `format` is not [`BOX_FORMAT_VERSION`](crate::puzzle_box::BOX_FORMAT_VERSION).
    #[error("box file format {found} is not supported; this build reads format {supported}")]
    UnsupportedFormat {
        /// The `format` in the file.
        found: u32,
        /// [`BOX_FORMAT_VERSION`](crate::puzzle_box::BOX_FORMAT_VERSION).
        supported: u32,
    },
    /// A name is longer than the wire field that carries it through the
    /// graph (it could load and never run).
    #[error("{kind} `{name}` is {bytes} bytes, but {field} holds {max}: use a shorter name")]
    DoesNotFitTheWire {
        /// `action`, `object`, `percept`, `percept value`, `label`.
        kind: &'static str,
        /// The name.
        name: String,
        /// Its length in bytes.
        bytes: usize,
        /// The field's room.
        max: usize,
        /// The wire field.
        field: &'static str,
    },
    /// A name (box, variable, value, action, object, percept, label) is empty.
    #[error("{what} has an empty name")]
    EmptyName {
        /// What it is, e.g. `variable #2`.
        what: String,
    },
    /// Two items of one kind share a name.
    #[error("duplicate {kind} `{name}`")]
    DuplicateName {
        /// `variable`, `action`, `action phrase`, `object`, `label`, …
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A variable without values.
    #[error("variable `{variable}` has no values")]
    NoValues {
        /// The variable.
        variable: String,
    },
    /// A variable lists one value twice.
    #[error("variable `{variable}` lists value `{value}` twice")]
    DuplicateValue {
        /// The variable.
        variable: String,
        /// The repeated value.
        value: String,
    },
    /// `initial` is not one of `values`.
    #[error("initial value `{initial}` of variable `{variable}` is not one of its values: {}", .values.join(", "))]
    InitialNotInValues {
        /// The variable.
        variable: String,
        /// The initial value given.
        initial: String,
        /// The variable's values.
        values: Vec<String>,
    },
    /// More variables than [`MAX_VARIABLES`](crate::puzzle_box::MAX_VARIABLES).
    #[error("the box declares {count} variables; at most {max} are supported")]
    TooManyVariables {
        /// Number declared.
        count: usize,
        /// [`MAX_VARIABLES`](crate::puzzle_box::MAX_VARIABLES).
        max: usize,
    },
    /// More values than [`MAX_VALUES`](crate::puzzle_box::MAX_VALUES).
    #[error("variable `{variable}` declares {count} values; at most {max} are supported")]
    TooManyValues {
        /// The variable.
        variable: String,
        /// Number declared.
        count: usize,
        /// [`MAX_VALUES`](crate::puzzle_box::MAX_VALUES).
        max: usize,
    },
    /// No `[[actions]]`.
    #[error("the box declares no actions; add at least one [[actions]] table")]
    NoActions,
    /// A rule, effect, object or label names an undeclared variable.
    #[error("{context}: unknown variable `{variable}`; declared variables are: {}", .known.join(", "))]
    UnknownVariable {
        /// Where, e.g. `rule #2 (lid-opens) when`.
        context: String,
        /// The name used.
        variable: String,
        /// The declared variables.
        known: Vec<String>,
    },
    /// A rule, effect or label uses a value the variable does not have.
    #[error("{context}: `{value}` is not a value of variable `{variable}`; its values are: {}", .values.join(", "))]
    UnknownValue {
        /// Where.
        context: String,
        /// The variable.
        variable: String,
        /// The value used.
        value: String,
        /// The variable's values.
        values: Vec<String>,
    },
    /// An effect with neither or both of `cycle` and `set`, or an empty `set`.
    #[error("action `{action}`: bad effect: {reason}")]
    BadEffect {
        /// The action.
        action: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// An action names an undeclared object.
    #[error("action `{action}` acts on unknown object `{object}`; declared objects are: {}", .known.join(", "))]
    UnknownObject {
        /// The action.
        action: String,
        /// The object named.
        object: String,
        /// The declared objects.
        known: Vec<String>,
    },
    /// An object declares a percept name twice (constant and state).
    #[error("object `{object}` declares percept `{percept}` twice")]
    DuplicatePercept {
        /// The object.
        object: String,
        /// The percept.
        percept: String,
    },
    /// An object location with NaN or infinity.
    #[error("object `{object}` has a non-finite location_mm")]
    NonFiniteLocation {
        /// The object.
        object: String,
    },
    /// A rule with an empty `then`.
    #[error("{rule} has an empty `then`; a rule must set at least one variable")]
    EmptyRule {
        /// The rule, e.g. `rule #3 (song-plays)`.
        rule: String,
    },
    /// `max_rule_firings = 0`.
    #[error("max_rule_firings must be at least 1")]
    ZeroRuleFirings,
    /// An action or label phrase without words.
    #[error("{what} has an empty phrase")]
    EmptyPhrase {
        /// E.g. `action Button-Press`.
        what: String,
    },
    /// A label name that is not one lowercase word.
    #[error("label `{label}` must be one lowercase word (a-z, 0-9, '-', '_')")]
    InvalidLabelName {
        /// The label.
        label: String,
    },
}
