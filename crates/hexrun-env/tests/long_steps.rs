//! Long decision intervals of a healthy gait end healthy: the engine's Zeno detection is per RK4
//! step, not per call.

use hexrun_env::{orbit::paper_params, EnvConfig, FlatTask, HexEnv, Task};

#[test]
fn control_dt_10_at_frequency_2_is_not_an_event_storm() {
    let mut params = paper_params();
    params.frequency = 2.0;
    let mut cfg = EnvConfig::new(params, Task::Flat(FlatTask));
    cfg.control_dt = 10.0;
    let mut env = HexEnv::new(cfg).unwrap();
    env.reset(Some(0), None).unwrap();
    for k in 0..6 {
        let info = *env.step(&[0.0f32; 8]).unwrap();
        assert!(info.num_events > 200, "{} events", info.num_events);
        assert!(!info.terminated, "step {k}: {:?}", info.failure);
    }
}
