//! The zenoh config of a bridge: a peer on the endpoints given (no
//! scouting unless `--scout`), retrying a peer that is not up yet, the
//! access control limited to its keys, and its TLS and user/password
//! ([`crate::security`]).

use crate::security::access_control;
use crate::{BridgeError, BridgeOptions};

/// The config of the bridge `opts`, whose imported and exported zenoh
/// keys are `imports` and `exports`.
///
/// # Errors
/// [`BridgeError::Zenoh`] if zenoh refuses a value.
pub(crate) fn zenoh_config(
    opts: &BridgeOptions,
    imports: &[String],
    exports: &[String],
) -> Result<zenoh::Config, BridgeError> {
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: &str| {
        c.insert_json5(k, v)
            .map_err(|e| BridgeError::Zenoh(format!("config {k} = {v}: {e}")))
    };
    set(&mut c, "mode", "\"peer\"")?;
    set(&mut c, "listen/endpoints", &json(&opts.listen))?;
    set(&mut c, "connect/endpoints", &json(&opts.connect))?;
    let scout = if opts.scout { "true" } else { "false" };
    set(&mut c, "scouting/multicast/enabled", scout)?;
    // Gossip tells a peer the other peers' locators, and zenoh then
    // connects to them: only with --scout, so that without it a bridge
    // reaches the endpoints given and no other.
    set(&mut c, "scouting/gossip/enabled", scout)?;
    // A peer that is not up yet (or went away) is retried in the
    // background (zenoh's peer default: no timeout), every second at most:
    // the bridge starts without it.
    set(&mut c, "connect/exit_on_failure", "false")?;
    set(
        &mut c,
        "connect/retry",
        "{ period_init_ms: 200, period_max_ms: 1000, period_increase_factor: 2 }",
    )?;
    set(
        &mut c,
        "access_control",
        &access_control(imports, exports).to_string(),
    )?;
    opts.security.apply(&mut c)?;
    Ok(c)
}
