//! What `sge bench` prints and writes: the console table, and with
//! `--report DIR` a Markdown page (`bench.md`) with SVG latency CDFs (log
//! latency axis) and the payload sweep, drawn with plotters.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{RigError, Step};

use plotters::prelude::*;

use super::chain::ChainRow;
use super::hop::HopRow;
use super::procs::{IdleSuite, MemorySuite};
use super::stats::Series;
use super::{BenchReport, Cdfs, Mode, Suites};

type Result<T, E = RigError> = std::result::Result<T, E>;

/// The console table of every suite that ran.
pub fn table(r: &BenchReport) -> String {
    let mut o = String::new();
    machine_line(&mut o, r);
    let s = &r.suites;
    hop_table(&mut o, &s.hop);
    payload_table(&mut o, s);
    chain_table(&mut o, &s.chain);
    if let Some(mem) = &s.memory {
        memory_table(&mut o, mem);
    }
    if let Some(idle) = &s.idle {
        idle_table(&mut o, idle);
    }
    o
}

/// The machine, its load at the start and end, and the `--quick` mark.
fn machine_line(o: &mut String, r: &BenchReport) {
    let m = &r.machine;
    let _ = writeln!(
        o,
        "machine: {} ({} cores), kernel {}, load {:.2} {:.2} {:.2} → {:.2} {:.2} {:.2}{}",
        m.cpu,
        m.cores,
        m.kernel,
        m.load_start[0],
        m.load_start[1],
        m.load_start[2],
        m.load_end[0],
        m.load_end[1],
        m.load_end[2],
        if r.quick {
            "  [--quick: not for quoting]"
        } else {
            ""
        }
    );
}

/// The hop suite's rows (nothing if it did not run).
fn hop_table(o: &mut String, hop: &[HopRow]) {
    if hop.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\nhop (one-way µs)        mode    bytes   raw p50   sge p50  ×p50   raw p99   sge p99  ×p99  send raw/sge p50  lost"
    );
    for h in hop {
        let _ = writeln!(
            o,
            "{:<23} {:<6} {:>6} {:>9.2} {:>9.2} {:>5.2} {:>9.2} {:>9.2} {:>5.2} {:>8.2}/{:<8.2} {:>4}",
            h.topic,
            h.mode.as_str(),
            h.bytes,
            h.raw_p50_us,
            h.sge_p50_us,
            h.ratio_p50,
            h.raw_p99_us,
            h.sge_p99_us,
            h.ratio_p99,
            h.raw_send_p50_us,
            h.sge_send_p50_us,
            h.lost
        );
    }
}

/// The payload suite's rows and its 6 MB / 64 B ratios (nothing if it did
/// not run).
fn payload_table(o: &mut String, s: &Suites) {
    if s.payload.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\npayload [u8]    mode    raw p50   sge p50  ×p50   raw p99   sge p99  ×p99  fill p50  lost"
    );
    for p in &s.payload {
        let _ = writeln!(
            o,
            "{:>12} B  {:<6} {:>9.2} {:>9.2} {:>5.2} {:>9.2} {:>9.2} {:>5.2} {:>9.1} {:>5}",
            p.bytes,
            p.mode.as_str(),
            p.raw_p50_us,
            p.sge_p50_us,
            p.ratio_p50,
            p.raw_p99_us,
            p.sge_p99_us,
            p.ratio_p99,
            p.fill_p50_us,
            p.lost
        );
    }
    for (mode, ratio) in &s.payload_ratio_6mb_64b {
        let _ = writeln!(
            o,
            "6,220,800 B / 64 B send→receive p50 ({}): {ratio:.2}×",
            mode.as_str()
        );
    }
}

/// The chain suite's rows (nothing if it did not run).
fn chain_table(o: &mut String, chain: &[ChainRow]) {
    if chain.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\nchain (µs)                                                   n      p50      p90      p99    p99.9      max  raw-sum p99  ×p99"
    );
    for c in chain {
        let _ = writeln!(
            o,
            "{:<58} {:>5} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>12.1} {:>5.2}",
            c.name,
            c.n,
            c.p50_us,
            c.p90_us,
            c.p99_us,
            c.p999_us,
            c.max_us,
            c.raw_sum_p99_us,
            c.ratio_p99
        );
    }
}

/// The memory suite: per camera size, the total and each process.
fn memory_table(o: &mut String, mem: &MemorySuite) {
    let _ = writeln!(o, "\nmemory (MB)");
    for size in &mem.sizes {
        let _ = writeln!(
            o,
            "  {}×{}: total {:.1} (shared memory {:.1} once + private)",
            size.width, size.height, size.total_mb, size.shm_total_mb
        );
        for p in &size.per_process {
            let _ = writeln!(
                o,
                "    {:<14} rss {:>7.1}  pss {:>7.1}  private {:>7.1}  shm mapped {:>7.1}",
                p.name, p.rss_mb, p.pss_mb, p.private_mb, p.shm_mapped_mb
            );
        }
    }
}

/// The idle suite: CPU per process.
fn idle_table(o: &mut String, idle: &IdleSuite) {
    let _ = writeln!(o, "\nidle CPU over {:.1} s ({}):", idle.seconds, idle.graph);
    for p in &idle.cpu_percent {
        let _ = writeln!(o, "    {:<14} {:>6.2} %", p.name, p.cpu_percent);
    }
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// One CDF line: its label, its points (µs, fraction), dashed (raw) or not.
struct Line<'a> {
    label: String,
    series: &'a Series,
    raw: bool,
}

/// An SVG chart of CDFs on a log latency axis.
fn cdf_svg(title: &str, lines: &[Line<'_>]) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 560)).into_drawing_area();
        root.fill(&WHITE).step("drawing the chart")?;
        let pts: Vec<Vec<(f64, f64)>> = lines.iter().map(|l| l.series.cdf()).collect();
        let lo = pts
            .iter()
            .flatten()
            .map(|p| p.0)
            .fold(f64::INFINITY, f64::min)
            .max(0.01);
        let hi = pts
            .iter()
            .flatten()
            .map(|p| p.0)
            .fold(0.0, f64::max)
            .max(lo * 10.0);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((lo * 0.8..hi * 1.25).log_scale(), 0.0..1.0)
            .step("drawing the chart")?;
        chart
            .configure_mesh()
            .x_desc("one-way latency, µs (log)")
            .y_desc("fraction ≤ x")
            .draw()
            .step("drawing the chart")?;
        for (i, (l, p)) in lines.iter().zip(&pts).enumerate() {
            let color = COLORS[(i / 2) % COLORS.len()];
            let style = if l.raw {
                color.stroke_width(1)
            } else {
                color.stroke_width(3)
            };
            chart
                .draw_series(LineSeries::new(p.iter().copied(), style))
                .step("drawing the chart")?
                .label(l.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .step("drawing the chart")?;
        root.present().step("drawing the chart")?;
    }
    Ok(svg)
}

/// The payload sweep: p50 send→receive against frame size, raw and sge.
fn sweep_svg(r: &BenchReport) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 520)).into_drawing_area();
        root.fill(&WHITE).step("drawing the chart")?;
        let rows = &r.suites.payload;
        let hi = rows
            .iter()
            .flat_map(|p| [p.raw_p50_us, p.sge_p50_us, p.raw_p99_us, p.sge_p99_us])
            .fold(1.0, f64::max);
        let mut chart = ChartBuilder::on(&root)
            .caption("[u8] frames: send→receive vs size", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((32.0..1.2e7).log_scale(), (0.1..hi * 2.0).log_scale())
            .step("drawing the chart")?;
        chart
            .configure_mesh()
            .x_desc("frame bytes (log)")
            .y_desc("µs (log)")
            .draw()
            .step("drawing the chart")?;
        let mut i = 0;
        for mode in [Mode::Poll, Mode::Event] {
            for (side, raw) in [("raw", true), ("sge-ipc", false)] {
                for (q, p99) in [("p50", false), ("p99", true)] {
                    let pts: Vec<(f64, f64)> = rows
                        .iter()
                        .filter(|p| p.mode == mode)
                        .map(|p| {
                            let v = match (raw, p99) {
                                (true, false) => p.raw_p50_us,
                                (true, true) => p.raw_p99_us,
                                (false, false) => p.sge_p50_us,
                                (false, true) => p.sge_p99_us,
                            };
                            (p.bytes as f64, v.max(0.1))
                        })
                        .collect();
                    if pts.is_empty() {
                        continue;
                    }
                    let color = COLORS[i % COLORS.len()];
                    i += 1;
                    let style = color.stroke_width(if raw { 1 } else { 3 });
                    chart
                        .draw_series(LineSeries::new(pts.clone(), style))
                        .step("drawing the chart")?
                        .label(format!("{side} {q} ({})", mode.as_str()))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                    chart
                        .draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
                        .step("drawing the chart")?;
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .step("drawing the chart")?;
        root.present().step("drawing the chart")?;
    }
    Ok(svg)
}

/// Writes `bench.md`, `bench.json` and the SVGs into `dir`.
///
/// # Errors
/// The folder or a file cannot be written, or a chart cannot be drawn.
pub fn write(dir: &Path, r: &BenchReport, cdfs: &Cdfs) -> Result<()> {
    std::fs::create_dir_all(dir).step(format!("creating {}", dir.display()))?;
    let mut md = String::new();
    let _ = writeln!(md, "# `sge bench`\n");
    let _ = writeln!(md, "Command: `{}`\n", r.command);
    let _ = writeln!(md, "```\n{}```\n", table(r));
    let mut charts = Vec::new();
    for mode in [Mode::Poll, Mode::Event] {
        let tag = format!("({})", mode.as_str());
        let lines: Vec<Line<'_>> = cdfs
            .hop
            .iter()
            .filter(|(l, _, _)| l.ends_with(&tag))
            .take(4)
            .flat_map(|(l, raw, sge)| {
                [
                    Line {
                        label: format!("raw {l}"),
                        series: raw,
                        raw: true,
                    },
                    Line {
                        label: format!("sge {l}"),
                        series: sge,
                        raw: false,
                    },
                ]
            })
            .collect();
        if !lines.is_empty() {
            charts.push((
                format!("hop_cdf_{}.svg", mode.as_str()),
                cdf_svg(
                    &format!("hop CDF {tag}: raw (thin) vs sge-ipc (thick)"),
                    &lines,
                )?,
            ));
        }
        let lines: Vec<Line<'_>> = cdfs
            .payload
            .iter()
            .filter(|(l, _, _)| l.ends_with(&tag))
            .flat_map(|(l, raw, sge)| {
                [
                    Line {
                        label: format!("raw {l}"),
                        series: raw,
                        raw: true,
                    },
                    Line {
                        label: format!("sge {l}"),
                        series: sge,
                        raw: false,
                    },
                ]
            })
            .collect();
        if !lines.is_empty() {
            charts.push((
                format!("payload_cdf_{}.svg", mode.as_str()),
                cdf_svg(
                    &format!("[u8] frame CDF {tag}: raw (thin) vs sge-ipc (thick)"),
                    &lines,
                )?,
            ));
        }
    }
    if !r.suites.payload.is_empty() {
        charts.push(("payload_sweep.svg".into(), sweep_svg(r)?));
    }
    if !cdfs.chain.is_empty() {
        let lines: Vec<Line<'_>> = cdfs
            .chain
            .iter()
            .map(|(l, s)| Line {
                label: l.clone(),
                series: s,
                raw: l.starts_with("raw"),
            })
            .collect();
        charts.push((
            "chain_cdf.svg".into(),
            cdf_svg("chain CDFs (real services)", &lines)?,
        ));
    }
    for (name, svg) in &charts {
        std::fs::write(dir.join(name), svg).step(format!("writing {name}"))?;
        let _ = writeln!(md, "![{name}]({name})\n");
    }
    std::fs::write(dir.join("bench.md"), md).step("writing bench.md")?;
    std::fs::write(dir.join("bench.json"), serde_json::to_string_pretty(r)?)
        .step("writing bench.json")?;
    Ok(())
}
