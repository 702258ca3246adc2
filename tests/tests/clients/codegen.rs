//! The client files generated from `sge-types`: the C header
//! (`examples/c/sge_types.h`, cbindgen over `shared-types/src`) and the
//! Python module (`examples/python/sge_types.py`, from that header).
//!
//! Both carry layout checks whose numbers come from `docs/topics.md`, whose
//! field tables `sge-types`' own tests keep equal to `offset_of!`/`size_of`:
//! C static asserts and Python asserts at import. The topic registry
//! (`sge_types::services::TOPICS`) gives the service and type names; the
//! wire enums give their values.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use sge_types::services::{PayloadKind, TOPICS};
use sge_types::{
    LearnerBehavior, LearnerEventKind, MotorState, RejectReason, ScaffoldKind, TransparencyCue,
};

/// The prefix of every C name of the header.
const C_PREFIX: &str = "sge_";

/// The workspace root.
pub fn root() -> PathBuf {
    sge_tests::build::workspace_root()
}

/// One type of `docs/topics.md`: `### \`sge::X\``, `size N, align A`, and
/// its field table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DocType {
    /// The name without `sge::`.
    pub name: String,
    /// `size_of`.
    pub size: usize,
    /// `align_of`.
    pub align: usize,
    /// Field name and offset, in order.
    pub fields: Vec<(String, usize)>,
}

/// Every type section of `docs/topics.md`.
///
/// # Panics
/// If the file is missing or a section is malformed.
pub fn doc_types() -> Vec<DocType> {
    let text = std::fs::read_to_string(root().join("docs/topics.md")).expect("read docs/topics.md");
    let mut out: Vec<DocType> = Vec::new();
    let mut current: Option<DocType> = None;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("### `sge::") {
            if let Some(t) = current.take() {
                out.push(t);
            }
            let name = rest.trim_end_matches('`').to_string();
            current = Some(DocType {
                name,
                size: 0,
                align: 0,
                fields: Vec::new(),
            });
        } else if line.starts_with("## ") || line.starts_with("### ") {
            if let Some(t) = current.take() {
                out.push(t);
            }
        } else if let Some(t) = current.as_mut() {
            if let Some(rest) = line.strip_prefix("size ") {
                let (size, align) = rest
                    .split_once(", align ")
                    .unwrap_or_else(|| panic!("bad size line of {}: {line}", t.name));
                t.size = size.trim().parse().expect("size");
                t.align = align.trim().parse().expect("align");
            } else if line.starts_with("| `") {
                let cells: Vec<&str> = line.split('|').map(str::trim).collect();
                // | `field` | `C type` | offset | size | meaning |
                let field = cells[1].trim_matches('`').to_string();
                let offset = cells[3]
                    .parse()
                    .unwrap_or_else(|_| panic!("bad offset in {line}"));
                t.fields.push((field, offset));
            }
        }
    }
    if let Some(t) = current.take() {
        out.push(t);
    }
    assert!(
        out.iter().all(|t| t.size > 0 && !t.fields.is_empty()),
        "a type section of docs/topics.md has no size line or no field table: {out:?}"
    );
    out
}

/// The wire enums: name, then (variant, value) in value order.
pub fn wire_enums() -> Vec<(&'static str, Vec<(&'static str, u8)>)> {
    macro_rules! e {
        ($t:ident) => {
            (
                stringify!($t),
                $t::ALL.iter().map(|v| (v.name(), v.as_u8())).collect(),
            )
        };
    }
    vec![
        e!(ScaffoldKind),
        e!(MotorState),
        e!(RejectReason),
        e!(TransparencyCue),
        e!(LearnerEventKind),
        e!(LearnerBehavior),
    ]
}

/// `sge/mocap/frame` → `MOCAP_FRAME`.
fn service_const(service: &str) -> String {
    service
        .trim_start_matches("sge/")
        .replace('/', "_")
        .to_uppercase()
}

fn strip_sge(type_name: &str) -> &str {
    type_name.strip_prefix("sge::").unwrap_or(type_name)
}

/// The C header, as committed in `examples/c/sge_types.h`.
///
/// # Panics
/// If cbindgen cannot parse `shared-types/src`.
pub fn c_header() -> String {
    let mut include: Vec<String> = Vec::new();
    for t in TOPICS {
        for name in [t.user_header.type_name, t.payload.type_name] {
            if let Some(n) = name.strip_prefix("sge::") {
                if !include.iter().any(|i| i == n) {
                    include.push(n.to_string());
                }
            }
        }
    }
    let mut cfg = cbindgen::Config {
        language: cbindgen::Language::C,
        include_guard: Some("SGE_TYPES_H".into()),
        no_includes: true,
        sys_includes: vec!["stddef.h".into(), "stdint.h".into()],
        style: cbindgen::Style::Type,
        header: Some(
            "/* The wire types of sge (crate sge-types), generated by cbindgen from\n \
             * shared-types/src by tests/tests/clients.rs: do not edit. Regenerate with\n \
             *   SGE_BLESS=1 cargo test -p sge-tests --test clients\n \
             * Layouts, topics and rules: docs/topics.md. FixedStr_N is a char[N]:\n \
             * NUL-padded UTF-8, not NUL-terminated when full. */"
                .into(),
        ),
        trailer: Some(trailer()),
        ..Default::default()
    };
    cfg.export.include = include;
    cfg.export.prefix = Some(C_PREFIX.into());
    cfg.export.item_types = vec![
        cbindgen::ItemType::Constants,
        cbindgen::ItemType::Structs,
        cbindgen::ItemType::Typedefs,
    ];
    let bindings = cbindgen::Builder::new()
        .with_config(cfg)
        .with_src(root().join("shared-types/src/lib.rs"))
        .generate()
        .expect("cbindgen over shared-types/src");
    let mut raw = Vec::new();
    bindings.write(&mut raw);
    let raw = String::from_utf8(raw).expect("UTF-8 header");
    drop_rust_initialisers(&raw)
}

/// Removes the associated `EMPTY` constants (Rust initialisers; cbindgen's C
/// rendering of them names `FixedStr_EMPTY`, which C has not) with their
/// doc comments.
fn drop_rust_initialisers(raw: &str) -> String {
    let lines: Vec<&str> = raw.lines().collect();
    let mut keep = vec![true; lines.len()];
    for (i, l) in lines.iter().enumerate() {
        let is_empty_const = l.starts_with(&format!("#define {C_PREFIX}"))
            && l.split_whitespace()
                .nth(1)
                .is_some_and(|n| n.ends_with("_EMPTY"));
        if !is_empty_const {
            continue;
        }
        keep[i] = false;
        // The doc comment just above: `/**` … ` */`.
        if i > 0 && lines[i - 1].trim() == "*/" {
            let mut j = i - 1;
            loop {
                keep[j] = false;
                if lines[j].trim_start().starts_with("/**") || j == 0 {
                    break;
                }
                j -= 1;
            }
        }
    }
    let mut out = String::new();
    for (l, k) in lines.iter().zip(keep) {
        if k {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

/// Type names, service names, enum values, and the layout asserts.
fn trailer() -> String {
    let mut s = String::new();
    s.push_str("\n/* The iceoryx2 service of every topic, and the type names its payload\n   and user header must be given (iceoryx2 matches by name and size). */\n");
    for t in TOPICS {
        let c = service_const(t.service);
        let _ = writeln!(s, "#define {C_PREFIX}SERVICE_{c} \"{}\"", t.service);
        let _ = writeln!(
            s,
            "#define {C_PREFIX}SERVICE_{c}_PAYLOAD \"{}\"",
            t.payload.type_name
        );
        let _ = writeln!(
            s,
            "#define {C_PREFIX}SERVICE_{c}_USER_HEADER \"{}\"",
            t.user_header.type_name
        );
        if t.payload_kind == PayloadKind::Slice {
            let _ = writeln!(
                s,
                "#define {C_PREFIX}SERVICE_{c}_IS_SLICE 1 /* a [{}] slice */",
                t.payload.type_name
            );
        }
    }
    let _ = writeln!(
        s,
        "\n/* V4L2 FourCC of packed RGB, 8 bits per channel (CameraFrameHeader.pixel_format). */\n#define {C_PREFIX}PIXEL_FORMAT_RGB3 0x{:08X}u",
        sge_types::camera::PIXEL_FORMAT_RGB3
    );
    s.push_str("\n/* Wire enums: the u8 fields hold these values; any other value is an\n   error to count, never to trust. */\n");
    for (name, variants) in wire_enums() {
        let _ = writeln!(s, "enum {{");
        for (v, value) in &variants {
            let _ = writeln!(s, "  {C_PREFIX}{name}_{v} = {value},");
        }
        let _ = writeln!(s, "}};");
        let _ = writeln!(
            s,
            "/* The name of a {name} value, or NULL if unknown. */\nstatic inline const char *{C_PREFIX}{name}_name(uint8_t v) {{\n  switch (v) {{"
        );
        for (v, value) in &variants {
            let _ = writeln!(s, "    case {value}: return \"{v}\";");
        }
        s.push_str("    default: return NULL;\n  }\n}\n");
    }
    s.push_str("\n/* Layout checks, from docs/topics.md (which sge-types' tests keep equal\n   to the Rust layout). */\n#ifdef __cplusplus\n#define SGE_STATIC_ASSERT(c, m) static_assert(c, m)\n#define SGE_ALIGNOF(t) alignof(t)\n#else\n#define SGE_STATIC_ASSERT(c, m) _Static_assert(c, m)\n#define SGE_ALIGNOF(t) _Alignof(t)\n#endif\n");
    for t in doc_types() {
        let c = format!("{C_PREFIX}{}", t.name);
        let _ = writeln!(
            s,
            "SGE_STATIC_ASSERT(sizeof({c}) == {}, \"sizeof {c}\");",
            t.size
        );
        let _ = writeln!(
            s,
            "SGE_STATIC_ASSERT(SGE_ALIGNOF({c}) == {}, \"alignof {c}\");",
            t.align
        );
        for (f, off) in &t.fields {
            let _ = writeln!(
                s,
                "SGE_STATIC_ASSERT(offsetof({c}, {f}) == {off}, \"offsetof {c}.{f}\");"
            );
        }
    }
    s
}

/// One struct of the header: name (without the prefix) and fields
/// (C type without the prefix, name, array dimensions).
type CStruct = (String, Vec<(String, String, Vec<String>)>);

/// The structs and integer constants of the generated header.
fn parse_header(header: &str) -> (Vec<CStruct>, BTreeMap<String, String>) {
    let mut structs = Vec::new();
    let mut consts = BTreeMap::new();
    let mut fields: Option<Vec<(String, String, Vec<String>)>> = None;
    for line in header.lines() {
        let t = line.trim();
        if t.starts_with("/*") || t.starts_with('*') {
            continue;
        }
        if let Some(rest) = t.strip_prefix(&format!("#define {C_PREFIX}")) {
            if let Some((name, value)) = rest.split_once(' ') {
                consts.insert(name.to_string(), value.trim().to_string());
            }
        } else if t == "typedef struct {" {
            fields = Some(Vec::new());
        } else if let Some(rest) = t.strip_prefix("} ") {
            if let Some(f) = fields.take() {
                let name = rest.trim_end_matches(';');
                let name = name.strip_prefix(C_PREFIX).unwrap_or(name).to_string();
                structs.push((name, f));
            }
        } else if let Some(f) = fields.as_mut() {
            let decl = t.trim_end_matches(';');
            let (ty, rest) = decl.split_once(' ').expect("a field declaration");
            let mut parts = rest.split('[');
            let name = parts.next().unwrap_or_default().to_string();
            let dims = parts.map(|d| d.trim_end_matches(']').to_string()).collect();
            let ty = ty.strip_prefix(C_PREFIX).unwrap_or(ty).to_string();
            f.push((ty, name, dims));
        }
    }
    (structs, consts)
}

fn py_ctype(ty: &str) -> String {
    match ty {
        "uint8_t" => "ctypes.c_uint8".into(),
        "uint16_t" => "ctypes.c_uint16".into(),
        "uint32_t" => "ctypes.c_uint32".into(),
        "uint64_t" => "ctypes.c_uint64".into(),
        "int32_t" => "ctypes.c_int32".into(),
        "int64_t" => "ctypes.c_int64".into(),
        "float" => "ctypes.c_float".into(),
        "double" => "ctypes.c_double".into(),
        other => match other.strip_prefix("FixedStr_") {
            Some(n) => format!("ctypes.c_char * {n}"),
            None => other.to_string(),
        },
    }
}

/// The Python module, as committed in `examples/python/sge_types.py`,
/// generated from the C header `header`.
///
/// # Panics
/// If the header has a field type or dimension the generator does not know.
pub fn python_module(header: &str) -> String {
    let (structs, consts) = parse_header(header);
    let mut s = String::new();
    s.push_str(
        "\"\"\"The wire types of sge as ctypes structures: generated from\nexamples/c/sge_types.h (itself generated from the crate sge-types) by\ntests/tests/clients.rs. Do not edit; regenerate with\n\n    SGE_BLESS=1 cargo test -p sge-tests --test clients\n\nImporting it checks every size, alignment and field offset against\ndocs/topics.md. char[N] fields (`ctypes.c_char * N`) read as the bytes before\nthe first NUL; an array of them (e.g. ScaffoldAct.labels) yields array\nobjects whose bytes are `.value`. Enum variants named `None` are `None_`.\nLayouts and rules: docs/topics.md.\n\"\"\"\n\nimport ctypes\nimport enum\nfrom typing import NamedTuple, Optional, Type\n\n",
    );
    py_consts(&mut s, &consts);
    py_structs(&mut s, &structs, &consts);
    py_enums(&mut s);
    py_topics(&mut s);
    py_layout(&mut s);
    s
}

/// Writes the header's numeric constants as Python names.
fn py_consts(s: &mut String, consts: &BTreeMap<String, String>) {
    for (name, value) in consts {
        if name.ends_with("_EMPTY") || name == "TYPES_H" {
            continue;
        }
        let value = match value.as_str() {
            "UINT32_MAX" => "0xFFFFFFFF".to_string(),
            v => v.trim_end_matches('u').to_string(),
        };
        if value.parse::<u64>().is_ok() || value.starts_with("0x") {
            let _ = writeln!(s, "{name} = {value}");
        }
    }
    s.push('\n');
}

/// Writes one `ctypes.Structure` class per C struct of the header.
fn py_structs(s: &mut String, structs: &[CStruct], consts: &BTreeMap<String, String>) {
    for (name, fields) in structs {
        if name.starts_with("FixedStr_") {
            continue;
        }
        let _ = writeln!(
            s,
            "\nclass {name}(ctypes.Structure):\n    \"\"\"`sge::{name}`.\"\"\"\n\n    _fields_ = ["
        );
        for (ty, field, dims) in fields {
            let mut t = py_ctype(ty);
            for d in dims.iter().rev() {
                let n = consts
                    .get(d.strip_prefix(C_PREFIX).unwrap_or(d))
                    .cloned()
                    .unwrap_or_else(|| d.clone());
                assert!(
                    n.parse::<usize>().is_ok(),
                    "unknown dimension {d} of {name}.{field}"
                );
                if t.contains(" * ") && !t.starts_with('(') {
                    t = format!("({t})");
                }
                t = format!("{t} * {n}");
            }
            let _ = writeln!(s, "        (\"{field}\", {t}),");
        }
        let _ = writeln!(
            s,
            "    ]\n\n    @staticmethod\n    def type_name() -> str:\n        \"\"\"The iceoryx2 type name.\"\"\"\n        return \"sge::{name}\"\n"
        );
    }
}

/// Writes the wire enums as `enum.IntEnum` classes with `parse`.
fn py_enums(s: &mut String) {
    s.push_str("\n# Wire enums: the uint8_t fields hold these values; any other value is an\n# error to count, never to trust (use `Enum.parse`).\n");
    for (name, variants) in wire_enums() {
        let _ = writeln!(
            s,
            "\nclass {name}(enum.IntEnum):\n    \"\"\"`{name}` values.\"\"\"\n"
        );
        for (v, value) in &variants {
            // `None` is a Python keyword: the member is `None_`.
            let member = if matches!(*v, "None" | "True" | "False") {
                format!("{v}_")
            } else {
                v.to_string()
            };
            let _ = writeln!(s, "    {member} = {value}");
        }
        let _ = writeln!(
            s,
            "\n    @classmethod\n    def parse(cls, value: int) -> Optional[\"{name}\"]:\n        \"\"\"The member for `value`, or None if unknown.\"\"\"\n        try:\n            return cls(value)\n        except ValueError:\n            return None\n"
        );
    }
}

/// Writes the `Topic` tuple type and the `TOPICS` registry.
fn py_topics(s: &mut String) {
    s.push_str("\nclass Topic(NamedTuple):\n    \"\"\"A topic: its service name, payload and user header types.\"\"\"\n\n    service: str\n    payload: Type\n    user_header: Type\n    is_slice: bool\n\n\nTOPICS = {\n");
    for t in TOPICS {
        let payload = match t.payload_kind {
            PayloadKind::Slice => "ctypes.c_uint8".to_string(),
            PayloadKind::Fixed => strip_sge(t.payload.type_name).to_string(),
        };
        let _ = writeln!(
            s,
            "    \"{}\": Topic(\"{}\", {payload}, {}, {}),",
            t.service,
            t.service,
            strip_sge(t.user_header.type_name),
            if t.payload_kind == PayloadKind::Slice {
                "True"
            } else {
                "False"
            }
        );
    }
}

/// Writes `_LAYOUT` from docs/topics.md and the import-time `check_layout`.
fn py_layout(s: &mut String) {
    s.push_str("}\n\n# (size, alignment, {field: offset}) of each type, from docs/topics.md.\n_LAYOUT = {\n");
    for t in doc_types() {
        let fields: Vec<String> = t
            .fields
            .iter()
            .map(|(f, o)| format!("\"{f}\": {o}"))
            .collect();
        let _ = writeln!(
            s,
            "    \"{}\": ({}, {}, {{{}}}),",
            t.name,
            t.size,
            t.align,
            fields.join(", ")
        );
    }
    s.push_str("}\n\n\ndef check_layout() -> None:\n    \"\"\"Raises AssertionError if a structure differs from docs/topics.md.\"\"\"\n    for name, (size, align, offsets) in _LAYOUT.items():\n        cls = globals()[name]\n        assert ctypes.sizeof(cls) == size, f\"sizeof {name}\"\n        assert ctypes.alignment(cls) == align, f\"alignment {name}\"\n        for field, offset in offsets.items():\n            assert getattr(cls, field).offset == offset, f\"offset {name}.{field}\"\n\n\ncheck_layout()\n");
}

/// `SGE_BLESS=1` rewrites the committed files instead of comparing.
pub fn bless() -> bool {
    std::env::var_os("SGE_BLESS").is_some()
}

/// Compares `fresh` with the committed file `rel` (or writes it under
/// `SGE_BLESS=1`); returns a failure message.
pub fn check_committed(rel: &str, fresh: &str) -> Result<(), String> {
    let path: PathBuf = root().join(rel);
    if bless() {
        std::fs::write(&path, fresh).map_err(|e| format!("write {}: {e}", path.display()))?;
        return Ok(());
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed == fresh {
        return Ok(());
    }
    let first = committed
        .lines()
        .zip(fresh.lines())
        .position(|(a, b)| a != b)
        .unwrap_or_else(|| committed.lines().count().min(fresh.lines().count()));
    Err(format!(
        "{} differs from a freshly generated one (first at line {}: committed {:?}, fresh {:?}); \
         regenerate with SGE_BLESS=1 cargo test -p sge-tests --test clients",
        rel_display(&path),
        first + 1,
        committed.lines().nth(first).unwrap_or("<end>"),
        fresh.lines().nth(first).unwrap_or("<end>"),
    ))
}

fn rel_display(p: &Path) -> String {
    p.strip_prefix(root()).unwrap_or(p).display().to_string()
}
