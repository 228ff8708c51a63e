//! `servotest rig-emulator`: runs the front-end emulator
//! ([`servotest::rig::emulator`]) serving a frame (`--frame`, default
//! esh-thesis) on a UDP port until Ctrl-C (or until `--die-after-s` kills
//! it), then prints its statistics.

use clap::Args;

use super::common::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE, definitions};
use servotest::frame::{self, Frame, Model};
use servotest::rig::protocol::v2::Wire;
use servotest::rig::{Emulator, EmulatorConfig};
use servotest::specimen;

/// Arguments of `servotest rig-emulator`.
#[derive(Debug, Args)]
pub struct EmulatorArgs {
    /// Address to listen on, HOST:PORT (e.g. 127.0.0.1:9000; port 0 picks one).
    #[arg(long)]
    pub listen: String,
    /// The frame to serve: a name in frames/ or a path to a .toml file
    /// (default esh-thesis; actuator-rig with --rig actuator). Its channels
    /// are the front end's, its [model] runs behind them.
    #[arg(long)]
    pub frame: Option<String>,
    /// The protocol version to speak: 2 (default; describes the frame's
    /// channels to the host) or 1 (only for a frame version 1 can
    /// describe: esh-thesis's channels).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub protocol: u8,
    /// Specimen name (in specimens/) or path to a .toml file (an esh or
    /// nominal model; not needed for the actuator rig).
    #[arg(long)]
    pub specimen: Option<String>,
    /// The model behind the link: esh (default: the frame's model) or
    /// actuator (short for --frame actuator-rig: the ch. 5 positioning rig,
    /// condition [A], quantised, LVDT noise 0.002 V).
    #[arg(long, default_value = "esh", value_parser = ["esh", "actuator"])]
    pub rig: String,
    /// Seed of the sensor noise (use the same as `run --seed` to compare).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sample interval, s (the procedure's interval_s must match; default:
    /// the frame's).
    #[arg(long)]
    pub interval_s: Option<f64>,
    /// Probability that a sample packet is dropped (seeded).
    #[arg(long, default_value_t = 0.0)]
    pub drop_rate: f64,
    /// One-way delay added to every sample packet, ms.
    #[arg(long, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Die (stop sending and answering) this long after the first START, s.
    #[arg(long)]
    pub die_after_s: Option<f64>,
    /// Print the final statistics as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The frame `a` serves: `--frame`, else the one `--rig` names; refused if
/// `--rig actuator` meets a frame whose model is not the actuator rig.
fn frame_of(a: &EmulatorArgs) -> Result<Frame, String> {
    let actuator = a.rig == "actuator";
    let name = a.frame.as_deref().unwrap_or(if actuator {
        frame::ACTUATOR_FRAME
    } else {
        frame::DEFAULT_FRAME
    });
    let (f, path) = frame::load(name, definitions().dirs("frames")).map_err(|e| e.to_string())?;
    if actuator && !matches!(f.model, Some(Model::Actuator(_))) {
        return Err(format!(
            "rig-emulator: --rig actuator, but frame `{}` ({}) has {}; leave out --rig or use --frame {}",
            f.id,
            path.display(),
            f.behind(),
            frame::ACTUATOR_FRAME
        ));
    }
    Ok(f)
}

/// Runs `servotest rig-emulator`; returns the exit code.
pub fn rig_emulator(a: EmulatorArgs) -> i32 {
    let frame = match frame_of(&a) {
        Ok(f) => f,
        Err(e) => {
            errln!("servotest: {e}");
            return EXIT_USAGE;
        }
    };
    let needs_specimen = matches!(frame.model, Some(Model::Esh(_) | Model::Nominal(_)));
    let spec = match (&a.specimen, needs_specimen) {
        (Some(name), _) => match specimen::load(name, definitions().dirs("specimens")) {
            Ok((s, _)) => s,
            Err(e) => {
                errln!("servotest: {e}");
                return EXIT_USAGE;
            }
        },
        (None, false) => specimen::Specimen::no_specimen(),
        (None, true) => {
            errln!(
                "servotest: rig-emulator: --specimen is required for frame `{}` ({})",
                frame.id,
                frame.behind()
            );
            return EXIT_USAGE;
        }
    };
    let mut cfg = EmulatorConfig::on_frame(frame, spec);
    cfg.wire = if a.protocol == 1 { Wire::V1 } else { Wire::V2 };
    cfg.seed = a.seed;
    cfg.interval_s = a.interval_s.unwrap_or(cfg.interval_s);
    cfg.drop_rate = a.drop_rate;
    cfg.delay_s = a.delay_ms * 1e-3;
    cfg.die_after_s = a.die_after_s;
    let emu = match Emulator::bind(&a.listen, cfg.clone()) {
        Ok(e) => e,
        Err(e) => {
            errln!("servotest: {e}");
            return match e {
                servotest::rig::EmulatorError::Config(_) => EXIT_USAGE,
                _ => EXIT_FAILURE,
            };
        }
    };
    let addr = emu
        .local_addr()
        .map(|a| a.to_string())
        .unwrap_or_else(|_| a.listen.clone());
    errln!(
        "servotest rig-emulator: listening on {addr} (connect with --rig udp://{addr}); frame {}, protocol {}, specimen {}, seed {}, interval {} s{}{}{}",
        cfg.frame.id,
        cfg.wire.version(),
        cfg.specimen.name,
        cfg.seed,
        cfg.interval_s,
        if cfg.drop_rate > 0.0 {
            format!(", drop rate {}", cfg.drop_rate)
        } else {
            String::new()
        },
        if cfg.delay_s > 0.0 {
            format!(", delay {} ms", a.delay_ms)
        } else {
            String::new()
        },
        cfg.die_after_s
            .map(|s| format!(", dies {s} s after the first START"))
            .unwrap_or_default()
    );
    let stop = super::common::stop_on_signals();
    match emu.run(stop) {
        Ok(st) => {
            if a.json {
                match serde_json::to_string_pretty(&st) {
                    Ok(s) => outln!("{s}"),
                    Err(e) => errln!("servotest: {e}"),
                }
            } else {
                errln!(
                    "servotest rig-emulator: {}; {} session(s), {} samples sent ({} dropped), {} commands on time, {} missed, {} late, {} malformed, {} foreign, {} watchdog trip(s), {} overrun(s)",
                    if st.died { "died as asked" } else { "stopped" },
                    st.sessions,
                    st.samples_sent,
                    st.samples_dropped,
                    st.commands_on_time,
                    st.missed_commands,
                    st.late_commands,
                    st.malformed_packets,
                    st.foreign_packets,
                    st.watchdog_trips,
                    st.overruns
                );
            }
            EXIT_OK
        }
        Err(e) => {
            errln!("servotest: {e}");
            EXIT_FAILURE
        }
    }
}
