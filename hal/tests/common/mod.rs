//! What the Sphinx integration tests share: their prerequisites.

use sge_hal::speech::sphinx::SphinxModel;
use sge_hal::speech::synth;

/// The model, or `None` (after printing why) when a prerequisite is
/// missing: the model, espeak-ng + sox, and with `adapt` SphinxTrain's
/// tools. `SGE_REQUIRE_SPHINX=1` (CI) makes a missing one a failure.
pub fn prerequisites(test: &str, adapt: bool) -> Option<SphinxModel> {
    let tools = if adapt {
        sge_hal::speech::adapt::tools()
            .map(|_| ())
            .map_err(|e| e.to_string())
    } else {
        Ok(())
    };
    let missing = match (SphinxModel::locate(None), synth::available(), tools) {
        (Ok(m), Ok(()), Ok(())) => return Some(m),
        (Err(e), _, _) => e.to_string(),
        (_, Err(e), _) | (_, _, Err(e)) => e,
    };
    if std::env::var_os("SGE_REQUIRE_SPHINX").is_some_and(|v| v == "1") {
        panic!("{test}: SGE_REQUIRE_SPHINX=1 but {missing}");
    }
    eprintln!("SKIPPED {test}: {missing}");
    None
}
