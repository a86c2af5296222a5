//! `footfall bench stack`: the report of `footfall_launch::bench`.

use footfall_launch::bench::StackBench;

pub fn render(b: &StackBench) -> String {
    let l = &b.plan_latency;
    let mut s = format!(
        "plan delivery, planner -> robot over zenoh/TCP on 127.0.0.1 ({} plans of {} bytes):\n  p50 {:.1} us, p99 {:.1} us, max {:.1} us\n",
        l.messages,
        l.bytes,
        l.p50_s * 1e6,
        l.p99_s * 1e6,
        l.max_s * 1e6
    );
    s.push_str("simulated robot (physics + sensors + controller at 1 kHz, no network):\n");
    for r in &b.real_time {
        s.push_str(&format!(
            "  {:<10} {:>8.1}x real time  ({:.1} us per tick, {} steps in {:.1} s of sim time)\n",
            r.model, r.real_time_factor, r.tick_us, r.steps, r.sim_time_s
        ));
    }
    match (b.replan_fraction_p50, b.replan_fraction_p99) {
        (Some(a), Some(c)) => s.push_str(&format!(
            "replan time / step period: p50 {:.1} %, p99 {:.1} % ({})\n",
            a * 100.0,
            c * 100.0,
            b.replan_note
        )),
        _ => s.push_str(&format!("replan time: {}\n", b.replan_note)),
    }
    s
}
