//! How long crazyflie-lib's handshake takes over the loopback link with the default radio
//! model (latency, jitter, budget): the "connect in under 2 s", measured rather than
//! asserted in a test.

use std::time::Duration;

use crazyflie_lib::{Crazyflie, NoTocCache};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
use rpf_sim::loopback::connection::LoopbackRadio;
use rpf_sim::loopback::radio::RadioConfig;

fn connect(c: &mut Criterion) {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().expect("tokio runtime");
    let mut group = c.benchmark_group("loopback");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("crazyflie-lib connect (handshake, TOCs, no cache)", |b| {
        b.to_async(&runtime).iter(|| async {
            let radio = LoopbackRadio::new(RadioConfig::default());
            let firmware =
                SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 1);
            let (link, _drone) = radio.connect(firmware);
            let cf = Crazyflie::connect_from_link(link, NoTocCache).await.expect("handshake");
            cf.disconnect().await;
        })
    });
    group.finish();
}

criterion_group!(benches, connect);
criterion_main!(benches);
