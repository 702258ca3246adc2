//! What the Sphinx service tests share: their prerequisites.

use sge_hal::speech::sphinx::SphinxModel;
use sge_hal::speech::synth;

/// Whether the Sphinx model and espeak-ng/sox are here; prints why not.
/// `SGE_REQUIRE_SPHINX=1` (CI) makes a missing one a failure.
pub fn prerequisites(test: &str) -> bool {
    let missing = match (SphinxModel::locate(None), synth::available()) {
        (Ok(_), Ok(())) => return true,
        (Err(e), _) => e.to_string(),
        (_, Err(e)) => e,
    };
    if std::env::var_os("SGE_REQUIRE_SPHINX").is_some_and(|v| v == "1") {
        panic!("{test}: SGE_REQUIRE_SPHINX=1 but {missing}");
    }
    eprintln!("{test} SKIPPED: {missing}");
    false
}
