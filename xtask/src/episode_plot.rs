//! `cargo xtask push ... --plot DIR`: one push's tilting episode as a
//! five-panel figure (`tilting-episode.png` and `.svg` in `DIR`): the tilt
//! (true and estimated), the three wheel commands, the true CoP along the
//! tipping edge (from the edge's midpoint, the wheels at the dashed lines),
//! the mode, and the planning time per cycle against the tilting budget.
//! docs/supervisor.md shows the one of `--direction 0 --force 60`.

use std::path::Path;

use omnimpc_testbench::Cycle;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::experiments::plot::{color, register_fonts};

/// The traces of one run, one point per cycle.
#[derive(Debug, Default)]
pub struct EpisodeTrace {
    tilt_true_deg: Vec<(f64, f64)>,
    tilt_estimated_deg: Vec<(f64, f64)>,
    wheels_rad_s: [Vec<(f64, f64)>; 3],
    cop_along_edge_m: Vec<(f64, f64)>,
    edge_half_length_m: f64,
    mode: Vec<(f64, f64)>,
    qp_time_us: Vec<(f64, f64)>,
    budget_us: f64,
}

/// The mode's row on the mode panel.
fn mode_level(name: &str) -> f64 {
    match name {
        "tilting" => 1.0,
        "landing" => 2.0,
        "safe_stop" => 3.0,
        _ => 0.0,
    }
}

impl EpisodeTrace {
    /// An empty trace; `budget_us` is drawn on the time panel.
    pub fn new(budget_us: f64) -> Self {
        Self {
            budget_us,
            ..Self::default()
        }
    }

    /// Add one cycle.
    pub fn push(&mut self, cycle: &Cycle<'_>) {
        let t = cycle.end_s;
        for (k, w) in self.wheels_rad_s.iter_mut().enumerate() {
            w.push((t, cycle.commands.wheel_speed_targets_rad_s[k]));
        }
        if let Some(truth) = cycle.truth {
            self.tilt_true_deg.push((t, truth.tilt_rad.to_degrees()));
        }
        let Some(controller) = cycle.controller else {
            return;
        };
        let d = controller.diagnostics();
        self.tilt_estimated_deg
            .push((t, d.tilt_angle_rad.to_degrees()));
        self.mode.push((t, mode_level(d.mode_name())));
        self.qp_time_us.push((t, d.qp_time_us));
        // The true CoP on the segment between the two grounded wheels.
        if let (Some(truth), Some(lifted)) = (cycle.truth, d.mode_lifted_wheel)
            && let Some(cop) = truth.cop_m
            && d.mode_name() == "tilting"
        {
            let i = lifted.index();
            let [a, b] = [(i + 1) % 3, (i + 2) % 3].map(|k| truth.wheel_contact_points_m[k]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let length = dx.hypot(dy);
            if length > 0.0 {
                let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                let along = ((cop[0] - mid[0]) * dx + (cop[1] - mid[1]) * dy) / length;
                self.cop_along_edge_m.push((t, along));
                self.edge_half_length_m = 0.5 * length;
            }
        }
    }

    /// Draw the figure into `dir` as `tilting-episode.png` and `.svg`.
    pub fn render(&self, dir: &Path, title: &str) -> Result<(), crate::TaskError> {
        register_fonts()?;
        std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let size = (900, 1250);
        let png = dir.join("tilting-episode.png");
        let svg = dir.join("tilting-episode.svg");
        self.draw(BitMapBackend::new(&png, size).into_drawing_area(), title)?;
        self.draw(SVGBackend::new(&svg, size).into_drawing_area(), title)?;
        Ok(())
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        title: &str,
    ) -> Result<(), crate::TaskError> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("plot: {e}");
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
        let panels = root.split_evenly((5, 1));
        // The episode: from 0.3 s before the first cycle out of `balanced`
        // to 0.5 s after the last one.
        let last = self.wheels_rad_s[0].last().map_or(1.0, |p| p.0);
        let away = || self.mode.iter().filter(|p| p.1 != 0.0).map(|p| p.0);
        let t_start = away().next().map_or(0.0, |t| (t - 0.3).max(0.0));
        let t_end = away().next_back().map_or(last, |t| (t + 0.5).min(last));
        let h = self.edge_half_length_m;
        let edge_ends = vec![
            ("wheel".to_string(), vec![(t_start, h), (t_end, h)], true),
            ("wheel".to_string(), vec![(t_start, -h), (t_end, -h)], true),
        ];
        let budget = vec![(t_start, self.budget_us), (t_end, self.budget_us)];
        let wheel_names = ["front left", "front right", "back"];
        let plots: [(&str, Vec<Line>); 5] = [
            (
                "tilt, deg",
                vec![
                    ("true".into(), self.tilt_true_deg.clone(), false),
                    ("estimated".into(), self.tilt_estimated_deg.clone(), false),
                ],
            ),
            (
                "wheel command, rad/s",
                (0..3)
                    .map(|k| {
                        (
                            wheel_names[k].to_string(),
                            self.wheels_rad_s[k].clone(),
                            false,
                        )
                    })
                    .collect(),
            ),
            (
                "CoP along the edge, m",
                std::iter::once((
                    "true CoP (tilting)".to_string(),
                    self.cop_along_edge_m.clone(),
                    false,
                ))
                .chain(edge_ends)
                .collect(),
            ),
            (
                "mode (0 bal, 1 tilt, 2 land, 3 stop)",
                vec![("mode".into(), self.mode.clone(), false)],
            ),
            (
                "planning time, us",
                vec![
                    ("qp_time_us".into(), self.qp_time_us.clone(), false),
                    ("tilting budget".into(), budget, true),
                ],
            ),
        ];
        for (area, (y_label, series)) in panels.iter().zip(plots.iter()) {
            draw_panel(area, y_label, series, (t_start, t_end)).map_err(e)?;
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

type Line = (String, Vec<(f64, f64)>, bool);

/// One panel: the `series` (name, points, dashed reference) over time.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    y_label: &str,
    series: &[Line],
    (t_start, t_end): (f64, f64),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let shown = |t: f64| t >= t_start && t <= t_end;
    for (_, points, _) in series {
        for &(_, y) in points.iter().filter(|p| p.1.is_finite() && shown(p.0)) {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = 0.08 * (hi - lo).max(1e-6);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(60)
        .build_cartesian_2d(t_start..t_end, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("time, s")
        .y_desc(y_label)
        .light_line_style(WHITE)
        .label_style(("sans-serif", 13))
        .draw()?;
    for (i, (name, points, reference)) in series.iter().enumerate() {
        let c = if *reference {
            RGBColor(120, 120, 120)
        } else {
            color(i)
        };
        let style = if *reference {
            c.stroke_width(1)
        } else {
            c.stroke_width(2)
        };
        if *reference && name == "wheel" {
            chart.draw_series(DashedLineSeries::new(points.iter().copied(), 6, 4, style))?;
            continue;
        }
        let drawn = if *reference {
            chart.draw_series(DashedLineSeries::new(points.iter().copied(), 6, 4, style))?
        } else {
            chart.draw_series(LineSeries::new(
                points.iter().copied().filter(|p| shown(p.0)),
                style,
            ))?
        };
        drawn
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}
