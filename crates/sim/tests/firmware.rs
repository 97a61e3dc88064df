//! The real firmware against the simulated hardware: what its init sequences leave in the
//! sensors' registers, and what its INFO/AUX packets say.

use firmware_proto::{Payload, RadioFrame};
use sim::device::{DeviceConfig, UnitParams};
use sim::sensors::{hmc6343, itg3200, mma8451q};
use sim::{Device, Stimulus};

fn device() -> (Device, UnitParams) {
    let p = UnitParams::draw(&DeviceConfig::default(), 5);
    (Device::new(&p, 0x2A).unwrap(), p)
}

#[test]
fn init_sequences_configure_the_sensors_as_specified() {
    let (d, _) = device();
    let a = &d.bus.accel;
    assert_eq!(a.register(mma8451q::XYZ_DATA_CFG), 0x01, "±4 g");
    assert_eq!(a.register(mma8451q::CTRL_REG2), 0x02, "high resolution");
    assert_eq!(
        a.register(mma8451q::CTRL_REG1),
        0x05,
        "800 Hz, LNOISE, active"
    );
    let g = &d.bus.gyro;
    assert_eq!(
        g.register(itg3200::DLPF_FS),
        0x19,
        "±2000 °/s, 188 Hz DLPF, 1 kHz"
    );
    assert_eq!(g.register(itg3200::PWR_MGM), 0x01, "PLL on X gyro");
    assert_eq!(g.register(itg3200::SMPLRT_DIV), 0x00);
    assert_eq!(d.bus.mag.eeprom(hmc6343::EEPROM_OM2), 0x02, "10 Hz");
}

#[test]
fn packets_carry_configuration_counters_and_temperatures() {
    let (mut d, p) = device();
    let mut infos = Vec::new();
    let mut aux = Vec::new();
    let mut seqs = Vec::new();
    for _ in 0..1300 {
        let t = d.next_sample_time();
        let stim = Stimulus {
            t,
            temp_c: 40.0,
            ..Stimulus::default()
        };
        let q = d.step(&stim).unwrap();
        for i in 0..q.len() {
            let f = RadioFrame::parse_with_crc(q.frame_mut(i)).unwrap();
            assert_eq!(f.address(), 0x2A);
            seqs.push(f.sequence());
            match f.payload() {
                Payload::Info(x) => infos.push(x),
                Payload::Aux(x) => aux.push(x),
                Payload::Imu(_) => {}
            }
        }
    }
    // one INFO per second (samples 0, 640, 1280)
    assert_eq!(infos.len(), 3);
    let i = infos[1];
    assert_eq!(
        (i.accel_xyz_data_cfg, i.gyro_dlpf_fs, i.sample_rate_hz),
        (0x01, 0x19, 640)
    );
    assert_eq!(
        (i.sample_clock_hz, i.sample_period_ticks_x256),
        (32768, 13107)
    );
    assert_eq!(
        (i.cal_adc_15t30, i.cal_adc_15t85),
        (p.diode.cal_15t30, p.diode.cal_15t85)
    );
    assert_eq!(
        i.uptime_ticks, 32768,
        "sample 640 is exactly one second of ticks"
    );
    // sequence numbers +1 per packet, wrapping
    assert!(seqs.windows(2).all(|w| w[1] == w[0].wrapping_add(1)));
    // AUX at 10 Hz, one sample after the mag command, temperatures valid and plausible
    assert_eq!(
        aux.iter().map(|a| a.counter).take(3).collect::<Vec<_>>(),
        [1, 65, 129]
    );
    for a in &aux {
        assert!(a.mag_valid() && a.temps_valid());
        let t = firmware_proto::nominal::gyro_temp_c(a.gyro_temp_raw());
        assert!((t - 40.0 - p.gyro_temp_error_c).abs() < 0.01, "{t}");
        let tm =
            firmware_proto::nominal::mcu_temp_c(a.mcu_temp_adc, i.cal_adc_15t30, i.cal_adc_15t85)
                .unwrap();
        assert!((tm - 40.0).abs() < 1.0, "{tm}");
    }
}

#[test]
fn sample_instants_follow_the_drifting_crystal_within_one_tick() {
    let cfg = DeviceConfig {
        clock_ppm: 100.0,
        ..DeviceConfig::default()
    };
    let p = UnitParams::draw(&cfg, 9);
    let mut d = Device::new(&p, 1).unwrap();
    let tick = 1.0 / (32768.0 * (1.0 + 100e-6));
    let mut max_jitter: f64 = 0.0;
    for k in 0..6400u64 {
        let t = d.next_sample_time();
        let ideal = k as f64 / 640.0 / (1.0 + 100e-6);
        max_jitter = max_jitter.max((t - ideal).abs());
        assert!(
            t <= ideal + 1e-12 && ideal - t < tick,
            "sample {k}: {t} vs {ideal}"
        );
        d.step(&Stimulus {
            t,
            ..Stimulus::default()
        })
        .unwrap();
    }
    // 51/52-tick steps: the largest lag behind the ideal instant is 0.8 tick
    assert!(
        (max_jitter / tick - 0.8).abs() < 1e-6,
        "{}",
        max_jitter / tick
    );
    // after 10 s of device time (6400 samples = 327680 ticks) the true time is 1 ms short
    let t = d.next_sample_time();
    assert!((t - 10.0 / (1.0 + 100e-6)).abs() < 1e-12);
}
