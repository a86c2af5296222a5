//! The figure of a campaign ([`crate::campaign`]): per obstacle kind, the rate of obstacles
//! passed by size with its 95 % interval, drawn by `footfall-plot`.

use footfall_plot::{palette, Axis, Figure, Legend, Mark, Panel, Series};

use crate::campaign::{Bin, CampaignReport};

/// One panel per obstacle kind: the rate passed per size bin with its interval.
pub fn campaign_figure(r: &CampaignReport) -> Figure {
    let n = r.by_kind.len().max(1) as f64;
    let mut fig = Figure::new(
        &format!(
            "{}: obstacles passed by size, {} courses (crossed {:.0} %)",
            r.spec.model.name(),
            r.spec.courses,
            100.0 * r.success.rate
        ),
        (360 * r.by_kind.len().max(1) as u32, 360),
    );
    for (i, k) in r.by_kind.iter().enumerate() {
        let (what, unit, f) = k.kind.size_display();
        let mid = |b: &Bin| 0.5 * (b.size[0] + b.size[1]) * f;
        let mut p = Panel::new(
            k.kind.name(),
            Axis::new(&if unit.is_empty() {
                what.to_string()
            } else {
                format!("{what} ({unit})")
            })
            .range(
                k.bins.first().map_or(0.0, |b| b.size[0] * f),
                k.bins.last().map_or(1.0, |b| b.size[1] * f),
            ),
            Axis::new("passed (%)").range(0.0, 105.0),
        )
        .legend(Legend::LowerLeft);
        let rated: Vec<&Bin> = k.bins.iter().filter(|b| b.passed.trials > 0).collect();
        p.push(Series::new(
            "passed",
            rated
                .iter()
                .map(|b| (mid(b), 100.0 * b.passed.rate))
                .collect(),
            Mark::LineDots,
            palette(0),
        ));
        p.push(Series::new(
            "95 % interval",
            rated
                .iter()
                .flat_map(|b| [(mid(b), 100.0 * b.passed.lo), (mid(b), 100.0 * b.passed.hi)])
                .collect(),
            Mark::Segments,
            palette(1),
        ));
        fig = fig.add([i as f64 / n, 0.0, (i + 1) as f64 / n, 1.0], p);
    }
    fig
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::{self, CampaignSpec, WalkReport, WalkSpec};
    use footfall_model::ModelKind;

    #[test]
    fn a_campaign_is_drawn_one_panel_per_obstacle_kind() {
        let dir =
            std::env::temp_dir().join(format!("footfall-campaign-fig-{}", std::process::id()));
        let spec = CampaignSpec {
            model: ModelKind::Cgw,
            courses: 2,
            seed: 1,
            realtime: false,
            jobs: 1,
            out: dir.clone(),
            keep_all: false,
            odometry_error: false,
            slam: false,
            five_link: Default::default(),
        };
        // walks that reach the end without the stack
        let walk = |_: &WalkSpec| -> anyhow::Result<WalkReport> {
            Ok(WalkReport {
                ending: "reached_end".into(),
                footholds: vec![0.0, 1e3],
                ..Default::default()
            })
        };
        let r = campaign::run(&spec, walk, |_, _| {}).unwrap();
        assert!(!r.by_kind.is_empty());
        let path = dir.join("campaign.svg");
        campaign_figure(&r).write(&path).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        for k in &r.by_kind {
            assert!(svg.contains(k.kind.name()), "{} missing", k.kind.name());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
