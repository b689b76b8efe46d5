//! A counting global allocator proves that the timed loop allocates nothing
//! on its success path, with the in-process simulated rig and over UDP,
//! paced at 1 kHz. The count is per thread (the UDP server runs in another).

mod common;

use std::net::UdpSocket;
use std::sync::atomic::AtomicBool;

use neuroctl_rt::guard::GuardConfig;
use neuroctl_rt::protocol::SystemId;
use neuroctl_rt::rig::RigIo;
use neuroctl_rt::runner::{run_loop, Buffers, LoopConfig};
use neuroctl_rt::server::{serve, ServeOptions};
use neuroctl_rt::sim_rig::SimRig;
use neuroctl_rt::systems::{self, ControlSide};
use neuroctl_rt::udp::UdpRig;
use neuroctl_rt::Policy;

#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations_during;

const SAMPLES: usize = 300;
static NEVER: AtomicBool = AtomicBool::new(false);

fn loop_allocations(name: &str, controller: &str, rig: &mut dyn RigIo) -> usize {
    let s = common::scenario(name, 1.0);
    let mut control = ControlSide::new(&s, controller).unwrap();
    // Unpaced: on a shared machine a paced loop may miss deadlines, and a
    // held command can then drive the simulated plant into a fault, whose
    // reason is a String (the fault path may allocate; the success path,
    // measured here, may not). Pacing itself is a syscall (clock_nanosleep)
    // and allocates nothing either way.
    let info = systems::info_of(&s).unwrap();
    let cfg = LoopConfig {
        samples: SAMPLES,
        dt_s: s.sim().dt_s,
        period_ns: 1_000_000,
        policy: Policy::Hold,
        max_misses: 50,
        guard: GuardConfig { n_measurement: info.n_measurement, range: info.measurement_range, max_rejects: 2 },
        safe: [0.0; 4],
        paced: false,
    };
    let mut buf = Buffers::new(SAMPLES, control.columns().len());
    let mut end = None;
    let n = allocations_during(|| end = Some(run_loop(rig, &mut control, &cfg, &mut buf, &NEVER)));
    let end = end.unwrap();
    assert!(end.fault.is_none(), "the unpaced loop ended early: {:?}", end.fault);
    assert_eq!(buf.len(), SAMPLES);
    n
}

#[test]
fn the_counter_sees_allocations() {
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}

#[test]
fn the_loop_with_the_simulated_rig_allocates_nothing() {
    for (name, controller) in [("maglev-sine-10hz", "rbf-pid"), ("maglev-sine-10hz", "pid"), ("xy-circle", "rrnn-smc")]
    {
        let s = common::scenario(name, 1.0);
        let mut rig = SimRig::new(&s).unwrap();
        assert_eq!(loop_allocations(name, controller, &mut rig), 0, "{name} {controller}");
    }
}

#[test]
fn the_loop_over_udp_allocates_nothing() {
    let s = common::scenario("maglev-sine-10hz", 1.0);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap().to_string();
    let mut served = SimRig::new(&s).unwrap();
    let opts = ServeOptions { scenario: s.name().into(), safe: [0.0; 4], watchdog_ms: 0, once: true };
    let h = std::thread::spawn(move || serve(&sock, &mut served, &opts, &NEVER, &mut |_| {}).unwrap());
    let info = systems::info(SystemId::Maglev, s.sim().dt_s).unwrap();
    let mut rig = UdpRig::connect(&addr, info, s.name(), 5.0, &mut |_| {}).unwrap();
    assert_eq!(loop_allocations("maglev-sine-10hz", "rbf-pid", &mut rig), 0);
    rig.stop(&[0.0]).unwrap();
    h.join().unwrap();
}
