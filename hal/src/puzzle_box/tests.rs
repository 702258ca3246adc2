//! Tests of the box model, the simulator and the planner (SGE-SPEC R10).

use std::collections::BTreeMap;

use proptest::prelude::*;

use super::*;

fn paper() -> PuzzleBox {
    PuzzleBox::new(BoxSpec::paper())
}

fn run(b: &mut PuzzleBox, actions: &[&str]) {
    for a in actions {
        b.apply(a).unwrap();
    }
}

fn state_of(spec: &BoxSpec, pairs: &[(&str, &str)]) -> BoxState {
    spec.state_from_map(pairs.iter().copied()).unwrap()
}

// ------------------------------------------------------------- the paper's box

#[test]
fn paper_box_loads_with_the_papers_actions_and_objects() {
    // R10.1: exactly the paper's five actions, in order.
    let spec = BoxSpec::paper();
    let names: Vec<_> = spec.actions().iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "Button-Press",
            "Slider-Left",
            "Slider-Right",
            "Switch-Left",
            "Switch-Right"
        ]
    );
    let objects: Vec<_> = spec.objects().iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        objects,
        ["button", "lid", "light", "slider", "speaker", "switch"]
    );
    assert_eq!(spec.name(), "paper-puzzle-box");
    assert_eq!(spec.max_rule_firings(), DEFAULT_MAX_RULE_FIRINGS);
    // Same as loading the file from disk.
    let from_disk =
        BoxSpec::load(concat!(env!("CARGO_MANIFEST_DIR"), "/boxes/paper.toml")).unwrap();
    assert_eq!(from_disk, spec);
}

#[test]
fn paper_box_initial_state() {
    // R10.2: white, switch right, slider right, lid closed, silent.
    let b = paper();
    assert_eq!(b.value("light"), Some("white"));
    assert_eq!(b.value("switch"), Some("right"));
    assert_eq!(b.value("slider"), Some("right"));
    assert_eq!(b.value("lid"), Some("closed"));
    assert_eq!(b.value("sound"), Some("silent"));
    assert_eq!(b.value("nonsense"), None);
    assert_eq!(
        b.spec().describe(&b.state()),
        "switch=right slider=right light=white lid=closed sound=silent"
    );
}

#[test]
fn button_cycles_the_light_through_all_colours() {
    // R10.2: white → red → yellow → green → blue → white.
    let mut b = paper();
    let mut seen = vec![b.value("light").unwrap().to_string()];
    for _ in 0..5 {
        let o = b.apply("Button-Press").unwrap();
        assert_eq!(b.spec().changed_names(o.changed), ["light"]);
        seen.push(b.value("light").unwrap().to_string());
    }
    assert_eq!(seen, ["white", "red", "yellow", "green", "blue", "white"]);
    assert_eq!(b.value("lid"), Some("closed"));
}

#[test]
fn lid_opens_with_both_left_on_white_in_either_order() {
    // R10.2: slider and switch both left while white → lid opens.
    for order in [
        ["Slider-Left", "Switch-Left"],
        ["Switch-Left", "Slider-Left"],
    ] {
        let mut b = paper();
        b.apply(order[0]).unwrap();
        assert_eq!(b.value("lid"), Some("closed"), "one left is not enough");
        let o = b.apply(order[1]).unwrap();
        assert_eq!(b.value("lid"), Some("open"));
        assert!(o.changed.contains(b.spec().variable_index("lid").unwrap()));
    }
}

#[test]
fn lid_opens_when_the_colour_comes_round_to_white_with_both_left() {
    // R10.2: the rule is checked after every action, including the button.
    let mut b = paper();
    run(&mut b, &["Button-Press", "Slider-Left", "Switch-Left"]);
    assert_eq!(b.value("light"), Some("red"));
    assert_eq!(
        b.value("lid"),
        Some("closed"),
        "both left on red does not open"
    );
    run(&mut b, &["Button-Press", "Button-Press", "Button-Press"]);
    assert_eq!(b.value("light"), Some("blue"));
    assert_eq!(b.value("lid"), Some("closed"));
    b.apply("Button-Press").unwrap();
    assert_eq!(b.value("light"), Some("white"));
    assert_eq!(b.value("lid"), Some("open"));
}

#[test]
fn lid_does_not_open_on_any_other_colour_or_with_one_side_right() {
    // R10.2 negative cases, over every colour and switch/slider setting.
    let spec = BoxSpec::paper();
    for colour in ["white", "red", "yellow", "green", "blue"] {
        for switch in ["left", "right"] {
            for slider in ["left", "right"] {
                for action in spec.actions() {
                    let s = state_of(
                        &spec,
                        &[("light", colour), ("switch", switch), ("slider", slider)],
                    );
                    let idx = spec.action_index(&action.name).unwrap();
                    let (next, _) = spec.step(&s, idx).unwrap();
                    let opened = spec.value_of(&next, "lid") == Some("open");
                    let should = spec.value_of(&next, "light") == Some("white")
                        && spec.value_of(&next, "switch") == Some("left")
                        && spec.value_of(&next, "slider") == Some("left");
                    assert_eq!(opened, should, "{} from {}", action.name, spec.describe(&s));
                }
            }
        }
    }
}

#[test]
fn lid_closes_with_both_right_on_yellow() {
    // R10.2: both right while yellow → lid closes.
    let spec = BoxSpec::paper();
    let mut b = paper();
    run(&mut b, &["Slider-Left", "Switch-Left"]);
    assert_eq!(b.value("lid"), Some("open"));
    run(&mut b, &["Button-Press", "Button-Press"]);
    assert_eq!(b.value("light"), Some("yellow"));
    b.apply("Slider-Right").unwrap();
    assert_eq!(b.value("lid"), Some("open"), "one right is not enough");
    let o = b.apply("Switch-Right").unwrap();
    assert_eq!(b.value("lid"), Some("closed"));
    assert_eq!(spec.changed_names(o.changed), ["switch", "lid"]);

    // Both right on another colour does not close.
    let mut b = paper();
    run(
        &mut b,
        &[
            "Slider-Left",
            "Switch-Left",
            "Button-Press",
            "Slider-Right",
            "Switch-Right",
        ],
    );
    assert_eq!(b.value("light"), Some("red"));
    assert_eq!(b.value("lid"), Some("open"));
    // …until the colour steps to yellow.
    b.apply("Button-Press").unwrap();
    assert_eq!(b.value("lid"), Some("closed"));
}

#[test]
fn song_plays_when_lid_open_and_colour_changes_to_blue_then_stops() {
    // R10.2: lid open and the colour changes to blue → song; the song stops at
    // the next action [decision].
    let spec = BoxSpec::paper();
    let sound = spec.variable_index("sound").unwrap();
    let mut b = paper();
    run(
        &mut b,
        &[
            "Slider-Left",
            "Switch-Left",
            "Button-Press",
            "Button-Press",
            "Button-Press",
        ],
    );
    assert_eq!(b.value("light"), Some("green"));
    assert_eq!(b.value("sound"), Some("silent"));
    let o = b.apply("Button-Press").unwrap();
    assert_eq!(b.value("light"), Some("blue"));
    assert_eq!(b.value("sound"), Some("playing"));
    assert_eq!(spec.changed_names(o.changed), ["light", "sound"]);

    // Already blue, something else changes: no (new) song; the old one stops.
    let o = b.apply("Slider-Right").unwrap();
    assert_eq!(b.value("sound"), Some("silent"));
    assert!(o.changed.contains(sound));
    assert_eq!(spec.changed_names(o.changed), ["slider", "sound"]);
    let o = b.apply("Slider-Left").unwrap();
    assert_eq!(b.value("light"), Some("blue"));
    assert_eq!(b.value("sound"), Some("silent"), "not when already blue");
    assert_eq!(spec.changed_names(o.changed), ["slider"]);
}

#[test]
fn song_stops_even_at_a_no_op_action() {
    // R10.2: the song stops at the next action, whatever it is.
    let spec = BoxSpec::paper();
    let s = state_of(&spec, &[("lid", "open"), ("light", "green")]);
    let press = spec.action_index("Button-Press").unwrap();
    let (s, _) = spec.step(&s, press).unwrap();
    assert_eq!(spec.value_of(&s, "sound"), Some("playing"));
    let right = spec.action_index("Switch-Right").unwrap(); // already right
    let (t, changed) = spec.step(&s, right).unwrap();
    assert_eq!(spec.value_of(&t, "sound"), Some("silent"));
    assert_eq!(spec.changed_names(changed), ["sound"]);
}

#[test]
fn no_song_when_lid_closed_and_colour_changes_to_blue() {
    // R10.2: the song needs the lid open.
    let mut b = paper();
    run(&mut b, &["Button-Press"; 4]);
    assert_eq!(b.value("light"), Some("blue"));
    assert_eq!(b.value("sound"), Some("silent"));
}

#[test]
fn no_op_action_is_still_an_action() {
    // R10.2 [decision]: an action that changes nothing is still an action.
    let mut b = paper();
    let before = b.state();
    let o = b.apply("Switch-Right").unwrap();
    assert!(!o.changed_anything());
    assert!(o.changed.is_empty());
    assert_eq!(o.before, before);
    assert_eq!(o.after, before);
    assert_eq!(b.actions_taken(), 1);
}

#[test]
fn unknown_actions_are_errors_and_change_nothing() {
    let mut b = paper();
    let before = b.state();
    let err = b.apply("Dance").unwrap_err();
    assert!(matches!(err, ActionError::UnknownAction { .. }));
    assert!(err.to_string().contains("Button-Press"), "{err}");
    assert!(matches!(
        b.apply_index(99),
        Err(ActionError::UnknownActionIndex {
            index: 99,
            count: 5
        })
    ));
    assert_eq!(b.state(), before);
    assert_eq!(b.actions_taken(), 0);
}

#[test]
fn set_state_reset_and_readable_maps() {
    let spec = BoxSpec::paper();
    let mut b = paper();
    let s = state_of(&spec, &[("lid", "open"), ("light", "blue")]);
    b.set_state(&s).unwrap();
    assert_eq!(b.value("lid"), Some("open"));
    let map = spec.state_to_map(&b.state());
    assert_eq!(map.get("light").map(String::as_str), Some("blue"));
    assert_eq!(spec.state_from_map(&map).unwrap(), s);
    b.reset();
    assert_eq!(b.state(), spec.initial_state());

    // States of the wrong shape are rejected, not trusted.
    let bad = BoxState::from_indices(&[0, 0, 9, 0, 0]).unwrap();
    assert!(matches!(
        b.set_state(&bad),
        Err(StateError::ValueOutOfRange { index: 9, .. })
    ));
    let short = BoxState::from_indices(&[0, 0]).unwrap();
    assert!(matches!(
        b.set_state(&short),
        Err(StateError::WrongLength { .. })
    ));
    assert!(matches!(
        spec.step(&short, 0),
        Err(ActionError::InvalidState(_))
    ));
    assert!(matches!(
        spec.state_from_map([("light", "purple")]),
        Err(StateError::UnknownValue { .. })
    ));
    assert!(matches!(
        spec.state_from_map([("colour", "blue")]),
        Err(StateError::UnknownVariable { .. })
    ));
}

#[test]
fn observations_carry_constant_and_state_percepts() {
    // R10.3: the robot perceives objects and percepts, not variables.
    let mut b = paper();
    run(&mut b, &["Button-Press"]);
    let obs = b.observe();
    let names: Vec<_> = obs.iter().map(|o| o.object.as_str()).collect();
    assert_eq!(
        names,
        ["button", "lid", "light", "slider", "speaker", "switch"]
    );
    for o in &obs {
        assert_eq!(o.percept("toy"), Some("box"));
        assert_eq!(o.percept("type"), Some(o.object.as_str()));
        let mut sorted = o.percepts.clone();
        sorted.sort();
        assert_eq!(sorted, o.percepts, "percepts sorted by name");
    }
    let get = |name: &str| obs.iter().find(|o| o.object == name).unwrap();
    assert_eq!(
        get("button").percepts.len(),
        2,
        "button has no state percept"
    );
    assert_eq!(get("light").percept("color"), Some("red"));
    assert_eq!(get("switch").percept("position"), Some("right"));
    assert_eq!(get("slider").percept("position"), Some("right"));
    assert_eq!(get("lid").percept("state"), Some("closed"));
    assert_eq!(get("speaker").percept("sound"), Some("silent"));

    // observe_into reuses its buffer and agrees with observe.
    let mut buf = Vec::new();
    b.observe_into(&mut buf);
    assert_eq!(buf, obs);
    b.apply("Button-Press").unwrap();
    b.observe_into(&mut buf);
    assert_eq!(buf, b.observe());
    assert_eq!(
        buf.iter()
            .find(|o| o.object == "light")
            .unwrap()
            .percept("color"),
        Some("yellow")
    );
    buf.push(ObjectObservation::default());
    b.observe_into(&mut buf);
    assert_eq!(buf.len(), 6);
}

#[test]
fn labels_describe_states_for_simulated_teachers() {
    let spec = BoxSpec::paper();
    let names: Vec<_> = spec.labels().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        ["open", "closed", "song", "blue", "white", "green", "red", "yellow"]
    );
    let s = spec.initial_state();
    assert_eq!(spec.labels_holding(&s), ["closed", "white"]);
    assert_eq!(spec.label_holds("song", &s), Some(false));
    assert_eq!(spec.label_holds("purple", &s), None);
    let song = spec.label("song").unwrap();
    assert_eq!(song.phrases, ["a song"]);
    assert_eq!(song.goal_phrases, ["play a song"]);
}

// ------------------------------------------------------------------- planning

#[test]
fn bfs_finds_shortest_paths() {
    let spec = BoxSpec::paper();
    let init = spec.initial_state();
    let open = spec.matcher([("lid", "open")]).unwrap();
    let path = spec
        .shortest_path(&init, |_, s| open.matches(s), 10)
        .unwrap()
        .unwrap();
    let names: Vec<_> = path
        .iter()
        .map(|&a| spec.actions()[a].name.as_str())
        .collect();
    assert_eq!(
        names,
        ["Slider-Left", "Switch-Left"],
        "deterministic, file order"
    );

    let blue = spec.matcher([("light", "blue")]).unwrap();
    let path = spec
        .shortest_path(&init, |_, s| blue.matches(s), 10)
        .unwrap()
        .unwrap();
    assert_eq!(path, vec![0, 0, 0, 0]);

    // Song from the start: open (2) + 4 presses = 6.
    let song = spec.matcher([("sound", "playing")]).unwrap();
    let path = spec
        .shortest_path(&init, |_, s| song.matches(s), 10)
        .unwrap()
        .unwrap();
    assert_eq!(path.len(), 6);
    let mut b = paper();
    for &a in &path {
        b.apply_index(a).unwrap();
    }
    assert_eq!(b.value("sound"), Some("playing"));

    // Already there; depth bound respected; unreachable.
    assert_eq!(
        spec.shortest_path(&init, |_, s| !open.matches(s), 3)
            .unwrap(),
        Some(vec![])
    );
    assert_eq!(
        spec.shortest_path(&init, |_, s| blue.matches(s), 3)
            .unwrap(),
        None
    );
    assert_eq!(spec.shortest_path(&init, |_, _| false, 50).unwrap(), None);
}

#[test]
fn reachable_lists_every_state_with_its_distance() {
    // R10.7: near (1–2 actions) and far (> 2) states come from here.
    let spec = BoxSpec::paper();
    let init = spec.initial_state();
    let all = spec.reachable(&init, usize::MAX).unwrap();
    assert_eq!(all[0], (init, 0));
    // Distances agree with the BFS planner.
    for (s, d) in &all {
        let target = *s;
        let path = spec
            .shortest_path(&init, |_, x| *x == target, usize::MAX)
            .unwrap()
            .unwrap();
        assert_eq!(path.len(), *d);
    }
    assert!(all.windows(2).all(|w| w[0].1 <= w[1].1));
    let near = spec.reachable(&init, 1).unwrap();
    assert_eq!(near.len(), 4, "initial + red + slider left + switch left");
}

// ------------------------------------------------------------------ lever box

#[test]
fn lever_box_loads_and_runs_a_sequence() {
    // R10.3: a different box runs through the same code.
    let spec = BoxSpec::lever();
    assert_eq!(spec.actions().len(), 6);
    assert!(spec.action_index("Button-Press").is_none());
    let mut b = PuzzleBox::new(spec.clone());
    b.apply("Pull-Left-Lever").unwrap();
    b.apply("Pull-Right-Lever").unwrap();
    assert_eq!(b.value("drawer"), Some("shut"), "dial still amber");
    let o = b.apply("Turn-Dial").unwrap();
    assert_eq!(b.value("dial"), Some("teal"));
    assert_eq!(b.value("drawer"), Some("open"));
    assert_eq!(b.value("chime"), Some("ringing"));
    assert_eq!(spec.changed_names(o.changed), ["dial", "drawer", "chime"]);
    // Closing by hand sticks (edge-triggered release), and the chime stops.
    b.apply("Close-Drawer").unwrap();
    assert_eq!(b.value("drawer"), Some("shut"));
    assert_eq!(b.value("chime"), Some("quiet"));
    // Dial round to teal again re-releases the drawer.
    b.apply("Turn-Dial").unwrap();
    b.apply("Turn-Dial").unwrap();
    assert_eq!(b.value("drawer"), Some("shut"));
    b.apply("Turn-Dial").unwrap();
    assert_eq!(b.value("drawer"), Some("open"));

    let obs = b.observe();
    let dial = obs.iter().find(|o| o.object == "dial").unwrap();
    assert_eq!(dial.percept("hue"), Some("teal"));
    assert_eq!(dial.percept("kind"), Some("dial"));
    assert_eq!(dial.percept("type"), None);

    let chime = spec.matcher([("chime", "ringing")]).unwrap();
    let path = spec
        .shortest_path(&spec.initial_state(), |_, s| chime.matches(s), 10)
        .unwrap()
        .unwrap();
    assert_eq!(path.len(), 3);
    let from_disk =
        BoxSpec::load(concat!(env!("CARGO_MANIFEST_DIR"), "/boxes/lever.toml")).unwrap();
    assert_eq!(from_disk, spec);
}

// ----------------------------------------------------------------- validation

const MINIMAL: &str = r#"
name = "tiny"
[[variables]]
name = "lamp"
values = ["off", "on"]
initial = "off"
[[actions]]
name = "Toggle"
object = "lamp"
phrase = "toggle the lamp"
effect = { cycle = "lamp" }
[[objects]]
name = "lamp"
location_mm = [0.0, 0.0, 0.0]
state_percepts = { glow = "lamp" }
"#;

fn load_err(text: &str) -> BoxLoadError {
    match BoxSpec::from_toml_str(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// MINIMAL with `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> String {
    assert!(MINIMAL.contains(from), "{from}");
    MINIMAL.replacen(from, to, 1)
}

#[test]
fn minimal_box_loads() {
    let spec = BoxSpec::from_toml_str(MINIMAL).unwrap();
    assert!(spec.rules().is_empty() && spec.labels().is_empty());
    let mut b = PuzzleBox::new(spec);
    b.apply("Toggle").unwrap();
    assert_eq!(b.value("lamp"), Some("on"));
    b.apply("Toggle").unwrap();
    assert_eq!(b.value("lamp"), Some("off"));
}

/// Checks that a box load error is the expected one.
type Check = fn(&BoxLoadError) -> bool;

/// A box file that is not TOML, or has a bad format, name or variable, and the check of its error.
fn syntax_and_variable_cases() -> Vec<(String, Check)> {
    use BoxLoadError as E;
    vec![
        ("not toml [[".into(), |e| matches!(e, E::Toml { .. })),
        (
            edit("name = \"tiny\"", "name = \"tiny\"\ncolour = 3"),
            |e| matches!(e, E::Toml { .. }),
        ),
        (
            edit("name = \"tiny\"", "name = \"tiny\"\nformat = 2"),
            |e| matches!(e, E::UnsupportedFormat { found: 2, .. }),
        ),
        (edit("name = \"tiny\"", "name = \"\""), |e| {
            matches!(e, E::EmptyName { .. })
        }),
        (edit("initial = \"off\"", "initial = \"dim\""), |e| {
            matches!(e, E::InitialNotInValues { .. })
        }),
        (edit("[\"off\", \"on\"]", "[]"), |e| {
            matches!(e, E::NoValues { .. })
        }),
        (edit("[\"off\", \"on\"]", "[\"off\", \"off\"]"), |e| {
            matches!(e, E::DuplicateValue { .. })
        }),
        (
            MINIMAL.replacen(
                "[[actions]]",
                "[[variables]]\nname = \"lamp\"\nvalues = [\"a\"]\ninitial = \"a\"\n[[actions]]",
                1,
            ),
            |e| {
                matches!(
                    e,
                    E::DuplicateName {
                        kind: "variable",
                        ..
                    }
                )
            },
        ),
    ]
}

/// A box file with a duplicate action, phrase, object or label, and the check of its error.
fn duplicate_name_cases() -> Vec<(String, Check)> {
    use BoxLoadError as E;
    vec![
        (
            format!(
                "{MINIMAL}[[actions]]\nname = \"Toggle\"\nobject = \"lamp\"\nphrase = \"x\"\neffect = {{ cycle = \"lamp\" }}\n"
            ),
            |e| matches!(e, E::DuplicateName { kind: "action", .. }),
        ),
        (
            format!(
                "{MINIMAL}[[actions]]\nname = \"Other\"\nobject = \"lamp\"\nphrase = \"Toggle the  lamp\"\neffect = {{ cycle = \"lamp\" }}\n"
            ),
            |e| matches!(e, E::DuplicateName { kind: "action phrase", .. }),
        ),
        (
            format!("{MINIMAL}[[objects]]\nname = \"lamp\"\nlocation_mm = [1.0, 0.0, 0.0]\n"),
            |e| matches!(e, E::DuplicateName { kind: "object", .. }),
        ),
        (
            format!(
                "{MINIMAL}[[labels]]\nname = \"on\"\nwhen = {{ lamp = \"on\" }}\n[[labels]]\nname = \"on\"\n"
            ),
            |e| matches!(e, E::DuplicateName { kind: "label", .. }),
        ),
    ]
}

/// A box file with a bad action, effect, object, percept or rule bound, and the check of its error.
fn action_and_object_cases() -> Vec<(String, Check)> {
    use BoxLoadError as E;
    vec![
        (
            r#"name = "x"
[[variables]]
name = "v"
values = ["a"]
initial = "a"
"#
            .into(),
            |e| matches!(e, E::NoActions),
        ),
        (
            edit("cycle = \"lamp\"", "cycle = \"lmap\""),
            |e| matches!(e, E::UnknownVariable { variable, .. } if variable == "lmap"),
        ),
        (
            edit("{ cycle = \"lamp\" }", "{ set = { lamp = \"bright\" } }"),
            |e| matches!(e, E::UnknownValue { value, .. } if value == "bright"),
        ),
        (
            edit("{ cycle = \"lamp\" }", "{ set = { lump = \"on\" } }"),
            |e| matches!(e, E::UnknownVariable { .. }),
        ),
        (edit("{ cycle = \"lamp\" }", "{ set = {} }"), |e| {
            matches!(e, E::BadEffect { .. })
        }),
        (edit("{ cycle = \"lamp\" }", "{}"), |e| {
            matches!(e, E::BadEffect { .. })
        }),
        (
            edit(
                "{ cycle = \"lamp\" }",
                "{ cycle = \"lamp\", set = { lamp = \"on\" } }",
            ),
            |e| matches!(e, E::BadEffect { .. }),
        ),
        (edit("object = \"lamp\"", "object = \"bulb\""), |e| {
            matches!(e, E::UnknownObject { .. })
        }),
        (
            edit("phrase = \"toggle the lamp\"", "phrase = \" ,. \""),
            |e| matches!(e, E::EmptyPhrase { .. }),
        ),
        (edit("glow = \"lamp\"", "glow = \"lantern\""), |e| {
            matches!(e, E::UnknownVariable { .. })
        }),
        (
            edit(
                "state_percepts",
                "percepts = { glow = \"x\" }\nstate_percepts",
            ),
            |e| matches!(e, E::DuplicatePercept { .. }),
        ),
        (edit("[0.0, 0.0, 0.0]", "[nan, 0.0, 0.0]"), |e| {
            matches!(e, E::NonFiniteLocation { .. })
        }),
        (edit("[0.0, 0.0, 0.0]", "[0.0, 0.0]"), |e| {
            matches!(e, E::Toml { .. })
        }),
        (
            edit("name = \"tiny\"", "name = \"tiny\"\nmax_rule_firings = 0"),
            |e| matches!(e, E::ZeroRuleFirings),
        ),
    ]
}

/// A box file with a bad rule or label, and the check of its error.
fn rule_and_label_cases() -> Vec<(String, Check)> {
    use BoxLoadError as E;
    vec![
        (
            format!("{MINIMAL}[[rules]]\nwhen = {{ lamp = \"on\" }}\nthen = {{}}\n"),
            |e| matches!(e, E::EmptyRule { .. }),
        ),
        (
            format!("{MINIMAL}[[rules]]\nwhen = {{ lamp = \"blue\" }}\nthen = {{ lamp = \"off\" }}\n"),
            |e| matches!(e, E::UnknownValue { .. }),
        ),
        (
            format!("{MINIMAL}[[rules]]\nwhen = {{ bulb = \"on\" }}\nthen = {{ lamp = \"off\" }}\n"),
            |e| matches!(e, E::UnknownVariable { .. }),
        ),
        (
            format!("{MINIMAL}[[rules]]\nchanged = [\"bulb\"]\nthen = {{ lamp = \"off\" }}\n"),
            |e| matches!(e, E::UnknownVariable { .. }),
        ),
        (
            format!("{MINIMAL}[[rules]]\nthen = {{ lamp = \"dim\" }}\n"),
            |e| matches!(e, E::UnknownValue { .. }),
        ),
        (format!("{MINIMAL}[[labels]]\nname = \"Lit Up\"\n"), |e| {
            matches!(e, E::InvalidLabelName { .. })
        }),
        (
            format!("{MINIMAL}[[labels]]\nname = \"lit\"\nwhen = {{ lamp = \"dim\" }}\n"),
            |e| matches!(e, E::UnknownValue { .. }),
        ),
        (format!("{MINIMAL}[[labels]]\nname = \"lit\"\nphrases = []\n"), |e| {
            matches!(e, E::EmptyPhrase { .. })
        }),
        (
            format!("{MINIMAL}[[labels]]\nname = \"lit\"\n[[labels]]\nname = \"on\"\nphrases = [\"Lit\"]\n"),
            |e| matches!(e, E::DuplicateName { kind: "label phrase", .. }),
        ),
    ]
}

/// A box file over the variable or value capacity, and the check of its error.
fn capacity_cases() -> Vec<(String, Check)> {
    use BoxLoadError as E;
    vec![
        (
            {
                let mut s = String::from("name = \"big\"\n");
                for i in 0..=MAX_VARIABLES {
                    s += &format!(
                        "[[variables]]\nname = \"v{i}\"\nvalues = [\"a\"]\ninitial = \"a\"\n"
                    );
                }
                s
            },
            |e| matches!(e, E::TooManyVariables { .. }),
        ),
        (
            {
                let values: Vec<String> = (0..=MAX_VALUES).map(|i| format!("\"x{i}\"")).collect();
                edit("[\"off\", \"on\"]", &format!("[{}]", values.join(", ")))
            },
            |e| matches!(e, E::TooManyValues { .. }),
        ),
    ]
}

#[test]
fn validation_errors_are_specific() {
    let cases: Vec<(String, Check)> = [
        syntax_and_variable_cases(),
        duplicate_name_cases(),
        action_and_object_cases(),
        rule_and_label_cases(),
        capacity_cases(),
    ]
    .concat();
    for (text, check) in &cases {
        let err = load_err(text);
        assert!(check(&err), "wrong error {err:?} for:\n{text}");
        assert!(!err.to_string().is_empty());
    }
}

#[test]
fn error_messages_say_what_to_do() {
    let err = load_err(&edit("cycle = \"lamp\"", "cycle = \"lmap\""));
    let msg = err.to_string();
    assert!(
        msg.contains("lmap") && msg.contains("declared variables are: lamp"),
        "{msg}"
    );
    let err = BoxSpec::load("/nonexistent/box.toml").unwrap_err();
    assert!(matches!(err, BoxLoadError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/box.toml"));
}

#[test]
fn rule_loops_are_errors_not_hangs() {
    // R10.2: rules that undo each other fail after max_rule_firings.
    let text = format!(
        "{MINIMAL}[[rules]]\nname = \"up\"\nwhen = {{ lamp = \"on\" }}\nthen = {{ lamp = \"off\" }}\n\
         [[rules]]\nname = \"down\"\nwhen = {{ lamp = \"off\" }}\nthen = {{ lamp = \"on\" }}\n"
    )
    .replacen("name = \"tiny\"", "name = \"tiny\"\nmax_rule_firings = 5", 1);
    let spec = BoxSpec::from_toml_str(&text).unwrap();
    let mut b = PuzzleBox::new(spec.clone());
    let before = b.state();
    let err = b.apply("Toggle").unwrap_err();
    assert!(
        matches!(err, ActionError::RuleLoop { bound: 5, .. }),
        "{err:?}"
    );
    assert_eq!(b.state(), before, "a failed action changes nothing");
    assert!(spec.shortest_path(&before, |_, _| false, 3).is_err());
}

#[test]
fn rules_restart_from_the_top_and_chain() {
    // R10.2: rules run to a fixed point; a rule can enable another.
    let text = r#"
name = "chain"
[[variables]]
name = "a"
values = ["0", "1"]
initial = "0"
[[variables]]
name = "b"
values = ["0", "1"]
initial = "0"
[[variables]]
name = "c"
values = ["0", "1"]
initial = "0"
[[actions]]
name = "Go"
object = "thing"
phrase = "go"
effect = { set = { a = "1" } }
[[rules]]
when = { b = "1" }
then = { c = "1" }
[[rules]]
when = { a = "1" }
then = { b = "1" }
[[objects]]
name = "thing"
location_mm = [0, 0, 0]
"#;
    let spec = BoxSpec::from_toml_str(text).unwrap();
    let (s, changed) = spec.step(&spec.initial_state(), 0).unwrap();
    assert_eq!(spec.describe(&s), "a=1 b=1 c=1");
    assert_eq!(changed.len(), 3);
}

// ------------------------------------------------------------------ proptests

fn both_boxes() -> [BoxSpec; 2] {
    [BoxSpec::paper(), BoxSpec::lever()]
}

proptest! {
    #[test]
    fn random_action_sequences_stay_in_range_and_step_agrees_with_apply(
        which in 0usize..2,
        actions in proptest::collection::vec(0usize..8, 0..60),
    ) {
        let spec = both_boxes()[which].clone();
        let mut b = PuzzleBox::new(spec.clone());
        let mut model = spec.initial_state();
        for a in actions {
            let result = b.apply_index(a);
            let stepped = spec.step(&model, a);
            if a >= spec.actions().len() {
                prop_assert!(result.is_err());
                prop_assert!(stepped.is_err());
                continue;
            }
            let outcome = result.unwrap();
            let (next, changed) = stepped.unwrap();
            prop_assert_eq!(outcome.after, next);
            prop_assert_eq!(outcome.changed, changed);
            prop_assert_eq!(outcome.before, model);
            prop_assert_eq!(outcome.changed, model.diff(&next));
            model = next;
            prop_assert!(spec.check_state(&b.state()).is_ok());
            for v in spec.variables() {
                let value = b.value(&v.name).unwrap();
                prop_assert!(v.values.iter().any(|x| x == value));
            }
            for o in b.observe() {
                for (_, value) in &o.percepts {
                    prop_assert!(!value.is_empty());
                }
            }
        }
    }

    #[test]
    fn arbitrary_states_step_without_panicking(
        raw in proptest::collection::vec(any::<u8>(), 0..20),
        action in any::<usize>(),
    ) {
        let spec = BoxSpec::paper();
        if let Ok(s) = BoxState::from_indices(&raw) {
            if let Ok((next, _)) = spec.step(&s, action) {
                prop_assert!(spec.check_state(&next).is_ok());
            }
        }
    }

    #[test]
    fn arbitrary_box_text_never_panics(text in "\\PC{0,400}") {
        let _ = BoxSpec::from_toml_str(&text);
    }

    #[test]
    fn mutated_paper_box_never_panics(pos in 0usize..4000, junk in "[a-z=\\[\\]{}\"#, 0-9\n]{0,12}") {
        let src = PAPER_BOX_TOML;
        let mut cut = pos.min(src.len());
        while !src.is_char_boundary(cut) {
            cut -= 1;
        }
        let text = format!("{}{}{}", &src[..cut], junk, &src[cut..]);
        if let Ok(spec) = BoxSpec::from_toml_str(&text) {
            let mut b = PuzzleBox::new(spec);
            for a in 0..b.spec().actions().len() {
                let _ = b.apply_index(a);
            }
            let _ = b.observe();
        }
    }

    #[test]
    fn state_maps_round_trip(actions in proptest::collection::vec(0usize..5, 0..20)) {
        let spec = BoxSpec::paper();
        let mut s = spec.initial_state();
        for a in actions {
            s = spec.step(&s, a).unwrap().0;
        }
        let map: BTreeMap<String, String> = spec.state_to_map(&s);
        prop_assert_eq!(spec.state_from_map(&map).unwrap(), s);
    }
}

/// A name longer than its wire field is refused at load, naming the field;
/// one that just fits loads (the boundary of `MotorCommand.action`, 32
/// bytes, and of a label, 16).
#[test]
fn names_that_do_not_fit_the_wire_are_refused_at_load() {
    let fits = "A".repeat(32);
    let text = PAPER_BOX_TOML.replace("name = \"Button-Press\"", &format!("name = \"{fits}\""));
    assert!(BoxSpec::from_toml_str(&text).is_ok());
    let long = "A".repeat(33);
    let text = PAPER_BOX_TOML.replace("name = \"Button-Press\"", &format!("name = \"{long}\""));
    let e = BoxSpec::from_toml_str(&text).unwrap_err();
    assert!(
        matches!(
            &e,
            BoxLoadError::DoesNotFitTheWire {
                kind: "action",
                bytes: 33,
                max: 32,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("sge::MotorCommand.action"), "{e}");
    let text = PAPER_BOX_TOML.replacen("name = \"blue\"", "name = \"a-very-long-label-x\"", 1);
    let e = BoxSpec::from_toml_str(&text).unwrap_err();
    assert!(
        matches!(
            &e,
            BoxLoadError::DoesNotFitTheWire {
                kind: "label",
                max: 16,
                ..
            }
        ),
        "{e}"
    );
}
