//! Draws docs/chain.png: both meshes' DTE of the two-stage gearbox (examples/trains/gearbox.toml)
//! at 10500 rpm through two chained GearPair stages (1e-5 s communication step, linear torque
//! extrapolation) over the monolithic train.
//!
//! `cargo run --release -p gearphase-fmu --example chain_plot [-- OUT.png]`

use gearphase::params::rpm_to_rad_s;
use gearphase::train::coupling::chain_stages;
use gearphase::train::{TrainConfig, TrainSim};
use gearphase_fmu::chain::Chain;
use plotters::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "docs/chain.png".into());
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "font")?;
    let train = TrainConfig::from_toml_str(
        include_str!("../../examples/trains/gearbox.toml"),
        "gearbox.toml",
    )?;
    let stages = chain_stages(&train)?;
    let w = rpm_to_rad_s(10500.0);
    let h = 1e-5;
    let mut chain = Chain::new(&stages, w, h)?;
    let mut mono = TrainSim::new(&train)?;
    mono.set_speed_rad_s(w)?;
    let (settle, record) = (30_000, 600);
    let mut rows = Vec::new();
    for k in 0..settle + record {
        chain.step()?;
        mono.step()?;
        if k >= settle {
            let t = (k + 1) as f64 * h * 1e3;
            let c = [chain.get(0, "dte")?, chain.get(1, "dte")?];
            rows.push((t, c, [mono.dte_m(0), mono.dte_m(1)]));
        }
    }
    let root = BitMapBackend::new(&out, (1000, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    for (g, area) in panels.iter().enumerate() {
        let ys = rows.iter().flat_map(|r| [r.1[g] * 1e6, r.2[g] * 1e6]);
        let (lo, hi) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
        let pad = 0.08 * (hi - lo);
        let (t0, t1) = (rows[0].0, rows[rows.len() - 1].0);
        let mut c = ChartBuilder::on(area)
            .caption(
                format!("stage {}: DTE at 10500 rpm (um)", g + 1),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))?;
        c.configure_mesh()
            .x_desc("time (ms)")
            .label_style(("sans-serif", 13))
            .draw()?;
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.0, r.2[g] * 1e6)),
            BLACK.stroke_width(3),
        ))?
        .label("monolithic train (core)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(3)));
        let red = RGBColor(214, 39, 40);
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.0, r.1[g] * 1e6)),
            red.stroke_width(1),
        ))?
        .label("two chained GearPair.fmu stages (flange coupling)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], red.stroke_width(1)));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
    }
    root.present()?;
    println!("wrote {out}");
    Ok(())
}
