//! Recordings made before `plan` carried `placement` and `capture_energy`: their messages, written
//! with the schema of the time ([`PLAN_MSG_SCHEMA_V1`]), decode as today's `PlanMsg` with those
//! fields empty once upgraded ([`upgrade_payload`]), and the frozen schema text is what the
//! encoder of the time wrote (checked with the independent decoder).

use footfall_msgs::*;
use serde::Serialize;
use serde_json::json;

/// `PlanMsg` as it was, field for field (the wire order).
#[derive(Debug, Clone, Serialize)]
struct PlanMsgV1 {
    header: Header,
    first_step: u64,
    based_on_impact: u64,
    nx: u32,
    nu: u32,
    x: Vec<f64>,
    u: Vec<f64>,
    k: Vec<f64>,
    u_min: Vec<f64>,
    u_max: Vec<f64>,
    footholds: Vec<f64>,
    energy: Vec<f64>,
    step_period_s: f64,
    iterations: u32,
    cost: f64,
    solve_time_s: f64,
    status: String,
    continued_reason: String,
}

fn v1(status: &str, continued: &str) -> PlanMsgV1 {
    PlanMsgV1 {
        header: Header {
            stamp_ns: 42,
            seq: 3,
            source: "planner".into(),
        },
        first_step: 8,
        based_on_impact: 7,
        nx: 2,
        nu: 1,
        x: vec![0.1, 0.2, 0.3, 0.4],
        u: vec![5.0, 6.0],
        k: vec![-1.0, -2.0, -3.0, -4.0],
        u_min: vec![0.0],
        u_max: vec![10.0],
        footholds: vec![1.5, 2.0],
        energy: vec![10.5, 10.4],
        step_period_s: 0.7,
        iterations: 4,
        cost: 1.25,
        solve_time_s: 0.031,
        status: status.into(),
        continued_reason: continued.into(),
    }
}

fn today(o: &PlanMsgV1) -> PlanMsg {
    PlanMsg {
        header: o.header.clone(),
        first_step: o.first_step,
        based_on_impact: o.based_on_impact,
        nx: o.nx,
        nu: o.nu,
        x: o.x.clone(),
        u: o.u.clone(),
        k: o.k.clone(),
        u_min: o.u_min.clone(),
        u_max: o.u_max.clone(),
        footholds: o.footholds.clone(),
        energy: o.energy.clone(),
        step_period_s: o.step_period_s,
        iterations: o.iterations,
        cost: o.cost,
        solve_time_s: o.solve_time_s,
        status: o.status.clone(),
        continued_reason: o.continued_reason.clone(),
        placement: Vec::new(),
        capture_energy: Vec::new(),
    }
}

fn encode_v1(m: &PlanMsgV1) -> Vec<u8> {
    cdr::serialize::<_, _, cdr::CdrLe>(m, cdr::Infinite).unwrap()
}

#[test]
fn todays_plan_schema_is_the_legacy_one_with_two_fields_appended() {
    let appended = PLAN_MSG_SCHEMA_V1.replacen(
        "string continued_reason\n",
        "string continued_reason\nuint8[] placement\nfloat64[] capture_energy\n",
        1,
    );
    assert_eq!(appended, PlanMsg::SCHEMA);
    let l = LEGACY_SCHEMAS
        .iter()
        .find(|l| l.schema == PLAN_MSG_SCHEMA_V1)
        .unwrap();
    assert_eq!((l.type_name, l.appended), (PlanMsg::TYPE_NAME, 2));
}

#[test]
fn a_legacy_plan_decodes_as_todays_with_no_curve_of_capture() {
    // every alignment of the message's end (the strings' lengths)
    for (status, continued) in [
        ("", ""),
        ("a", ""),
        ("ab", "x"),
        ("abc", "yy"),
        ("converged", "kept"),
    ] {
        let old = v1(status, continued);
        let bytes = encode_v1(&old);
        // today's decoder alone does not read it: the fields are missing at the end
        assert!(decode::<PlanMsg>(&bytes).is_err(), "{status:?}");
        // the shared helper other crates' tests write legacy recordings with agrees
        assert_eq!(testing::encode_plan_v1(&today(&old)), bytes);
        let up = upgrade_payload(PlanMsg::TYPE_NAME, PLAN_MSG_SCHEMA_V1, &bytes).unwrap();
        let plan: PlanMsg = decode(&up).unwrap_or_else(|e| panic!("{status:?}: {e}"));
        let want = today(&old);
        assert_eq!(plan, want);
        assert_eq!(plan.capture_energy_used(0), None);
        // the upgraded bytes are today's encoding of the same message
        assert_eq!(&*up, encode(&want).as_slice(), "{status:?}");
    }
    // today's schema: the bytes as they are; an unknown one: none
    let now = encode(&today(&v1("converged", "")));
    assert!(matches!(
        upgrade_payload(PlanMsg::TYPE_NAME, PlanMsg::SCHEMA, &now),
        Some(std::borrow::Cow::Borrowed(b)) if b == now.as_slice()
    ));
    assert!(upgrade_payload(PlanMsg::TYPE_NAME, "uint8 nothing\n", &now).is_none());
    assert!(upgrade_payload(Impact::TYPE_NAME, PLAN_MSG_SCHEMA_V1, &now).is_none());
}

#[test]
fn the_legacy_schema_text_decodes_legacy_bytes_with_mcap_ros2_support() {
    let old = v1("converged", "no feasible plan");
    let hex: String = encode_v1(&old).iter().map(|b| format!("{b:02x}")).collect();
    let case = json!({"type": PlanMsg::TYPE_NAME, "schema": PLAN_MSG_SCHEMA_V1, "cdr": hex,
                      "expected": serde_json::to_value(&old).unwrap()});
    testing::check_cdr(&json!([case]))
        .unwrap_or_else(|report| panic!("independent decoder disagrees:\n{report}"));
}

#[test]
fn a_plan_carries_its_curve_of_capture_where_the_energy_method_placed_the_step() {
    let mut p = today(&v1("converged", ""));
    p.placement = vec![PlanMsg::PLACED_GAIT, PlanMsg::PLACED_ACCUMULATE];
    p.capture_energy = vec![9.0, 9.25];
    let back: PlanMsg = decode(&encode(&p)).unwrap();
    assert_eq!(back.capture_energy_used(0), None);
    assert_eq!(back.capture_energy_used(1), Some(9.25));
    // one of the two alone, or of another length, or an unknown code, is inconsistent
    let mut one = p.clone();
    one.capture_energy.clear();
    assert!(decode::<PlanMsg>(&encode(&one)).is_err());
    let mut short = p.clone();
    short.placement.pop();
    short.capture_energy.pop();
    assert!(decode::<PlanMsg>(&encode(&short)).is_err());
    let mut code = p;
    code.placement[0] = 5;
    let e = decode::<PlanMsg>(&encode(&code)).unwrap_err();
    assert!(e.to_string().contains("`placement`"), "{e}");
}
