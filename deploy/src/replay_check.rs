//! `footfall replay FILE --check-planner`: the report of `footfall_launch::replay_check`.

use footfall_launch::replay_check::CheckReport;

/// The human report.
pub fn render(r: &CheckReport) -> String {
    let mut s = format!(
        "{}: {} impacts, {} recorded plans ({}, horizon {}, planner configuration {})\n",
        r.file, r.impacts, r.recorded_plans, r.model, r.horizon, r.config_source
    );
    for c in &r.checks {
        s.push_str(&format!(
            "  impact {:>3}: {}\n",
            c.impact,
            match &c.difference {
                None => "identical".to_string(),
                Some(d) => format!("differs: {d}"),
            }
        ));
    }
    s.push_str(&format!(
        "{} of {} replanned plans identical to the recorded ones\n",
        r.identical, r.compared
    ));
    s
}
