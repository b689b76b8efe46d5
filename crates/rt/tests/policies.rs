//! The overrun policies and the end of a run, on a simulated rig that loses
//! chosen packets or dies, with the loop unpaced (no wall clock: only the
//! losses the rig makes count), so every outcome is deterministic.

mod common;

use std::sync::atomic::AtomicBool;

use common::{equal_rows, offline, scenario, unpaced, Flaky};
use neuroctl_rt::realtime::run_with_rig;
use neuroctl_rt::Policy;
use neuroctl_sim::trace::Status;

const SCENARIO: &str = "maglev-sine-10hz";
const CONTROLLER: &str = "rbf-pid";
const DURATION_S: f64 = 1.0;

fn fault_sample(status: &Status) -> Option<usize> {
    match status {
        Status::Fault { sample, .. } => Some(*sample),
        Status::Ok => None,
    }
}

#[test]
fn with_nothing_lost_every_policy_computes_the_offline_trajectory() {
    let s = scenario(SCENARIO, DURATION_S);
    let off = offline(&s, CONTROLLER);
    for policy in [Policy::Halt, Policy::Hold, Policy::Skip] {
        let run =
            run_with_rig(&s, CONTROLLER, Box::new(Flaky::new(&s)), &unpaced(policy), &AtomicBool::new(false)).unwrap();
        assert_eq!(run.trace.status, Status::Ok, "{policy:?}");
        assert_eq!(run.trace.len(), off.len());
        assert_eq!(equal_rows(&run.trace, &off), off.len(), "{policy:?}");
        // Same metrics, plus the timing.
        let mut m = run.result.metrics.clone();
        m.as_object_mut().unwrap().remove("timing");
        assert_eq!(m, neuroctl_sim::run(&s, Some(CONTROLLER)).unwrap().0.metrics);
        assert_eq!(run.result.metrics["timing"]["deadline_misses"], 0);
    }
}

#[test]
fn halt_ends_the_run_at_the_first_lost_reading_and_writes_the_safe_command() {
    let s = scenario(SCENARIO, DURATION_S);
    let off = offline(&s, CONTROLLER);
    let mut rig = Flaky::new(&s);
    rig.lose_reading.insert(300);
    let stopped = rig.stopped_with.clone();
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
    let Status::Fault { reason, sample, .. } = &run.trace.status else { panic!("{:?}", run.trace.status) };
    assert_eq!(reason, "deadline missed");
    assert_eq!(*sample, 299);
    assert_eq!(run.trace.len(), 300);
    assert_eq!(equal_rows(&run.trace, &off), 299, "row 299's DAC value came with the lost reading");
    assert!(run.trace.get("dac").unwrap()[299].is_nan());
    assert_eq!(stopped.lock().unwrap().as_deref(), Some(&[0.0][..]));
    assert_eq!(run.result.metrics["timing"]["safe_command"], serde_json::json!([0.0]));
    assert_eq!(run.result.status, "fault");
}

#[test]
fn hold_writes_the_last_command_again_for_the_sample_after_a_lost_reading() {
    let s = scenario(SCENARIO, DURATION_S);
    let off = offline(&s, CONTROLLER);
    let mut rig = Flaky::new(&s);
    rig.lose_reading.insert(300);
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Hold), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(run.trace.len(), off.len());
    assert_eq!(equal_rows(&run.trace, &off), 299);
    let (held, dac) = (run.trace.get("held").unwrap(), run.trace.get("dac").unwrap());
    assert_eq!(held.iter().filter(|h| **h == 1.0).count(), 1);
    assert_eq!(held[300], 1.0);
    // Sample 300 wrote sample 299's command: the DAC shows the same value.
    assert_eq!(dac[300].to_bits(), off.get("dac").unwrap()[299].to_bits());
    assert!(run.trace.get("kp").unwrap()[300].is_nan(), "the controller did not run");
    assert_eq!(held[301], 0.0, "the controller runs again at once");
    assert_eq!(run.end.lost, 1);
    assert_eq!(run.end.held, 1);
}

#[test]
fn hold_after_a_lost_command_lets_the_rig_catch_up_with_its_dac_held() {
    let s = scenario(SCENARIO, DURATION_S);
    let mut rig = Flaky::new(&s);
    rig.lose_command.insert(300);
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Hold), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(run.end.held, 1);
    assert_eq!(run.trace.get("held").unwrap()[301], 1.0);
    // The tracking still converges: every sample after the loss has a gap.
    assert!(run.trace.get("gap").unwrap()[302..].iter().all(|g| g.is_finite()));
}

#[test]
fn skip_retransmits_after_a_lost_reading_or_command_and_keeps_the_offline_trajectory() {
    let s = scenario(SCENARIO, DURATION_S);
    let off = offline(&s, CONTROLLER);
    let mut rig = Flaky::new(&s);
    rig.lose_reading.extend([100, 101, 500]);
    rig.lose_command.extend([250, 700]);
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Skip), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(equal_rows(&run.trace, &off), off.len(), "the rig runs every sample once, in order");
    assert_eq!(run.end.lost, 5);
    assert_eq!(run.end.retransmissions, 5);
    assert_eq!(run.end.held, 0);
    assert!(run.end.slots > off.len() as u64, "skipped slots make the run longer on the wall clock");
}

#[test]
fn a_rig_that_dies_ends_the_run_within_two_samples_with_the_safe_command_under_every_policy() {
    let s = scenario(SCENARIO, DURATION_S);
    const DIES_AT: u64 = 400;
    for policy in [Policy::Halt, Policy::Hold, Policy::Skip] {
        let mut rig = Flaky::new(&s);
        rig.dead_from = Some(DIES_AT);
        let stopped = rig.stopped_with.clone();
        let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(policy), &AtomicBool::new(false)).unwrap();
        let at = fault_sample(&run.trace.status).unwrap_or_else(|| panic!("{policy:?}: no fault"));
        let last = run.end.last_reading.unwrap() as usize;
        assert_eq!(last, DIES_AT as usize - 1, "{policy:?}");
        assert!(at <= last + 2, "{policy:?}: fault at sample {at}, last reading {last}");
        if policy != Policy::Halt {
            assert!(run.result.fault.as_ref().unwrap().contains("rig stopped answering"), "{policy:?}");
        }
        assert_eq!(stopped.lock().unwrap().as_deref(), Some(&[0.0][..]), "{policy:?}");
        assert_eq!(run.result.metrics["timing"]["safe_command_acknowledged"], false);
    }
}

#[test]
fn a_fault_of_the_plant_ends_the_run_as_offline() {
    // The ball held at the magnet: the offline run faults; the real-time
    // run must fault at the same sample with the same reason and rows.
    let s = common::scenario_with(SCENARIO, DURATION_S, &[("faults.sensor_nan_at_s", "0.4")]);
    let (off_result, off) = neuroctl_sim::run(&s, Some(CONTROLLER)).unwrap();
    assert_eq!(off_result.status, "fault");
    let run = run_with_rig(&s, CONTROLLER, Box::new(Flaky::new(&s)), &unpaced(Policy::Halt), &AtomicBool::new(false))
        .unwrap();
    assert_eq!(run.result.fault, off_result.fault);
    assert_eq!(run.trace.len(), off.len());
    assert_eq!(equal_rows(&run.trace, &off), off.len());
}

#[test]
fn the_stop_flag_ends_the_run_with_a_fault_and_the_safe_command() {
    let s = scenario(SCENARIO, DURATION_S);
    let rig = Flaky::new(&s);
    let stopped = rig.stopped_with.clone();
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(true)).unwrap();
    assert_eq!(run.result.fault.as_deref(), Some("interrupted at t = 0.000000 s (sample 0)"));
    assert_eq!(run.trace.len(), 0);
    assert_eq!(stopped.lock().unwrap().as_deref(), Some(&[0.0][..]));
}

#[test]
fn the_xy_table_runs_as_offline_and_its_safe_command_is_zero_current() {
    let s = scenario("xy-circle", 0.5);
    let off = offline(&s, "rrnn-smc");
    let mut rig = Flaky::new(&s);
    rig.dead_from = Some(200);
    let stopped = rig.stopped_with.clone();
    let run = run_with_rig(&s, "rrnn-smc", Box::new(rig), &unpaced(Policy::Hold), &AtomicBool::new(false)).unwrap();
    assert_eq!(equal_rows(&run.trace, &off), 199, "rows up to the last reading");
    assert_eq!(stopped.lock().unwrap().as_deref(), Some(&[0.0, 0.0][..]));
    let run = run_with_rig(&s, "rrnn-smc", Box::new(Flaky::new(&s)), &unpaced(Policy::Halt), &AtomicBool::new(false))
        .unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(equal_rows(&run.trace, &off), off.len());
}

fn rejected_column(run: &neuroctl_rt::RtRun) -> Vec<f64> {
    run.trace.get("rejected").unwrap().to_vec()
}

#[test]
fn one_rejected_measurement_holds_the_last_command_and_the_run_goes_on() {
    let s = scenario(SCENARIO, DURATION_S);
    let off = offline(&s, CONTROLLER);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 5.5, -0.1] {
        let mut rig = Flaky::new(&s);
        rig.corrupt.insert(300, (0, bad));
        let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
        assert_eq!(run.trace.status, Status::Ok, "{bad}");
        // Row 299 is whole: the rejected reading still says what the DAC wrote.
        assert_eq!(equal_rows(&run.trace, &off), 300, "{bad}");
        let (held, rejected, dac) =
            (run.trace.get("held").unwrap(), rejected_column(&run), run.trace.get("dac").unwrap());
        assert_eq!((held[300], rejected[300]), (1.0, 1.0), "{bad}");
        assert_eq!(rejected.iter().filter(|r| **r == 1.0).count(), 1);
        assert_eq!(dac[300].to_bits(), off.get("dac").unwrap()[299].to_bits(), "{bad}: sample 300 held u_299");
        assert!(run.trace.get("kp").unwrap()[300].is_nan(), "{bad}: the controller did not see it");
        assert_eq!((run.end.rejected, run.end.first_rejected), (1, Some(300)), "{bad}");
        assert_eq!(run.result.metrics["timing"]["rejected_measurements"], 1);
    }
}

#[test]
fn two_rejected_measurements_in_a_row_fault_at_the_second_naming_rule_value_and_sample() {
    let s = scenario(SCENARIO, DURATION_S);
    for (bad, rule) in [(f64::NAN, "non-finite"), (f64::INFINITY, "non-finite"), (7.0, "out of range")] {
        for policy in [Policy::Halt, Policy::Hold, Policy::Skip] {
            let mut rig = Flaky::new(&s);
            rig.corrupt.extend([(300, (0, bad)), (301, (0, bad))]);
            let stopped = rig.stopped_with.clone();
            let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(policy), &AtomicBool::new(false)).unwrap();
            let fault = run.result.fault.clone().unwrap_or_default();
            assert_eq!(fault_sample(&run.trace.status), Some(301), "{bad} {policy:?}: {fault}");
            assert!(fault.contains(rule) && fault.contains(&format!("y[0] = {bad}")), "{fault}");
            assert!(fault.matches("(sample ").count() == 1 && !fault.contains("at sample"), "the sample once: {fault}");
            assert_eq!(run.result.status, "fault");
            assert_eq!(run.result.metrics["timing"]["reject_rule"], rule);
            assert_eq!(run.trace.len(), 301, "no row after the fault");
            assert_eq!(stopped.lock().unwrap().as_deref(), Some(&[0.0][..]), "the safe command");
        }
    }
    // Separated by an accepted reading, two are not "in a row".
    let mut rig = Flaky::new(&s);
    rig.corrupt.extend([(300, (0, f64::NAN)), (302, (0, f64::NAN))]);
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(run.end.rejected, 2);
}

#[test]
fn the_reject_limit_is_the_documented_count() {
    let s = scenario(SCENARIO, DURATION_S);
    for limit in [1u32, 3] {
        let mut rig = Flaky::new(&s);
        for k in 300..310 {
            rig.corrupt.insert(k, (0, f64::NAN));
        }
        let opts = neuroctl_rt::RtOptions { max_rejects: limit, ..unpaced(Policy::Hold) };
        let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &opts, &AtomicBool::new(false)).unwrap();
        assert_eq!(fault_sample(&run.trace.status), Some(300 + limit as usize - 1), "limit {limit}");
        assert_eq!(run.end.rejected, u64::from(limit));
    }
    assert_eq!(neuroctl_rt::guard::DEFAULT_MAX_REJECTS, 2);
}

#[test]
fn a_rejected_first_reading_writes_the_safe_command_for_sample_0() {
    let s = scenario(SCENARIO, DURATION_S);
    let mut rig = Flaky::new(&s);
    rig.corrupt.insert(0, (0, f64::NAN));
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.get("held").unwrap()[0], 1.0);
    assert_eq!(run.trace.get("dac").unwrap()[0], 0.0, "the DAC wrote the safe 0 V");
    assert_eq!(run.end.rejected, 1);
}

#[test]
fn the_x_y_tables_second_encoder_is_checked_against_its_travel() {
    let s = scenario("xy-circle", 0.5);
    let info = neuroctl_rt::systems::info_of(&s).unwrap();
    let beyond = info.measurement_range[1].hi * 1.01;
    let mut rig = Flaky::new(&s);
    rig.corrupt.extend([(100, (1, beyond)), (101, (1, beyond))]);
    let run = run_with_rig(&s, "rrnn-smc", Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
    let fault = run.result.fault.unwrap();
    assert!(fault.contains("y[1]") && fault.contains("out of range"), "{fault}");
    assert_eq!(fault_sample(&run.trace.status), Some(101));
}

#[test]
fn the_miss_budget_ends_a_run_with_more_misses_within_one_second_and_not_one_with_them_spread() {
    let s = scenario(SCENARIO, DURATION_S);
    // Unpaced, a slot is a sample: 1000 slots a second at T = 1 ms.
    let lose = |rig: &mut Flaky, every: u64| rig.lose_reading.extend((0..6).map(|i| 100 + every * i));
    for policy in [Policy::Hold, Policy::Skip] {
        // Six misses within 51 slots: a budget of 5 is exceeded at the sixth.
        let mut rig = Flaky::new(&s);
        lose(&mut rig, 10);
        let opts = neuroctl_rt::RtOptions { max_misses: Some(5), ..unpaced(policy) };
        let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &opts, &AtomicBool::new(false)).unwrap();
        let fault = run.result.fault.clone().unwrap_or_default();
        assert!(fault.starts_with("overload: 6 deadline misses within 1 s"), "{policy:?}: {fault}");
        assert_eq!(run.end.misses, 6, "{policy:?}");
        // A budget of 6 holds them.
        let mut rig = Flaky::new(&s);
        lose(&mut rig, 10);
        let opts = neuroctl_rt::RtOptions { max_misses: Some(6), ..unpaced(policy) };
        let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &opts, &AtomicBool::new(false)).unwrap();
        assert_eq!(run.trace.status, Status::Ok, "{policy:?}");
        // Six misses 350 slots apart: never 4 within a second (1000 slots),
        // so a budget of 3 holds them.
        let long = scenario(SCENARIO, 2.0);
        let mut rig = Flaky::new(&long);
        rig.lose_reading.extend([100, 450, 800, 1150, 1500, 1850]);
        let opts = neuroctl_rt::RtOptions { max_misses: Some(3), ..unpaced(policy) };
        let run = run_with_rig(&long, CONTROLLER, Box::new(rig), &opts, &AtomicBool::new(false)).unwrap();
        assert_eq!(run.trace.status, Status::Ok, "{policy:?}: {:?}", run.result.fault);
        assert_eq!(run.end.misses, 6);
    }
}

#[test]
fn paced_a_silent_rig_stops_the_loop_after_two_samples_and_20_ms_not_sooner() {
    let s = scenario(SCENARIO, DURATION_S);
    const DIES_AT: u64 = 100;
    let mut rig = Flaky::new(&s);
    rig.dead_from = Some(DIES_AT);
    let times = rig.times.clone();
    // `skip`: the trajectory is the offline one whatever the machine's load
    // (held samples could drop the ball before the rig dies).
    let opts = neuroctl_rt::RtOptions { paced: true, max_misses: Some(999), ..unpaced(Policy::Skip) };
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &opts, &AtomicBool::new(false)).unwrap();
    let fault = run.result.fault.clone().unwrap();
    assert!(fault.starts_with("rig stopped answering"), "{fault}");
    let (heard, stopped) = *times.lock().unwrap();
    let silence_ms = (stopped - heard) as f64 * 1e-6;
    assert!(silence_ms >= 20.0, "stopped {silence_ms} ms after the last reading");
    // Under `skip` the loop retransmits the last command, in the sample
    // whose reading is missing, until the silence ends it.
    let at = fault_sample(&run.trace.status).unwrap() as u64;
    assert_eq!(at, DIES_AT, "the sample whose reading never came");
    assert!(run.end.retransmissions >= 2);
    println!("silent rig: stopped {silence_ms:.1} ms after its last reading, at sample {at}");
}
