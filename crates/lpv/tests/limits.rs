//! Settings the adapter's limits refuse: `Lpv::new` (and `Lpv::bind`, for the geometry volume's
//! layer per RSM) give an `LpvError` naming the buffer, checked before anything is allocated, so
//! no validation error follows; settings that fit allocate without one.

mod common;

use lpv::{Allocation, Lpv, LpvError, Settings};
use std::sync::{Arc, Mutex};

/// A device of the test adapter whose storage buffers may hold at most `max` bytes, and the
/// validation errors it reports.
fn device_with_buffer_limit(max: u64) -> (wgpu::Device, Arc<Mutex<Vec<String>>>) {
    let ctx = common::gpu();
    let limits = wgpu::Limits { max_storage_buffer_binding_size: max, ..ctx.adapter.limits() };
    let (device, _queue) = pollster::block_on(ctx.adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("lpv.test.limits"),
        required_limits: limits,
        ..Default::default()
    }))
    .expect("a device with lower limits than the adapter's");
    let errors = Arc::new(Mutex::new(Vec::new()));
    let sink = errors.clone();
    device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| sink.lock().unwrap().push(e.to_string())));
    (device, errors)
}

fn largest_buffer(settings: &Settings, device: &wgpu::Device, rsms: usize) -> (&'static str, u64) {
    Lpv::allocations(settings, device.adapter_info().device_type, 256, 64, 64, rsms)
        .into_iter()
        .filter_map(|a| match a {
            Allocation::Buffer { label, bytes } => Some((label, bytes)),
            _ => None,
        })
        .max_by_key(|b| b.1)
        .unwrap()
}

#[test]
fn every_buffer_is_checked_against_the_adapter_before_allocation() {
    let settings = Settings { grid_resolution: 32, ..Settings::default() };
    let (probe, _) = device_with_buffer_limit(1 << 27);
    let (label, largest) = largest_buffer(&settings, &probe, 1);
    let sh = 3 * 16 * 32u64.pow(3);
    // The SH volumes are not the largest buffer: a limit between them and the largest is what
    // the old check, of the SH volumes alone, let through to a validation error.
    assert!(largest > sh, "{label} ({largest} bytes) is not larger than the SH volume ({sh})");
    let (device, errors) = device_with_buffer_limit(largest - 4);
    match Lpv::new(&device, &settings, 256, 64, 64) {
        Err(e @ LpvError::BufferTooLarge { .. }) => {
            let msg = e.to_string();
            assert!(!msg.contains('\n'), "{msg}");
            assert!(msg.contains("grid resolution 32") && msg.contains("the largest grid resolution"), "{msg}");
            if let LpvError::BufferTooLarge { label: l, bytes, largest: fits, .. } = e {
                assert_eq!((l, bytes), (label, largest));
                let fits = fits.expect("a smaller grid fits");
                let smaller = Settings { grid_resolution: fits, ..settings.clone() };
                assert!(largest_buffer(&smaller, &device, 1).1 <= largest - 4);
                let bigger = Settings { grid_resolution: fits + 1, ..settings.clone() };
                assert!(largest_buffer(&bigger, &device, 1).1 > largest - 4);
            }
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("Lpv::new accepted a grid whose {label} exceeds the limit"),
    }
    assert!(errors.lock().unwrap().is_empty(), "validation errors: {:?}", errors.lock().unwrap());

    // Exactly at the limit: everything allocates, with no validation error.
    let (device, errors) = device_with_buffer_limit(largest);
    let lpv = Lpv::new(&device, &settings, 256, 64, 64);
    assert!(lpv.is_ok(), "{:?}", lpv.err().map(|e| e.to_string()));
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    assert!(errors.lock().unwrap().is_empty(), "validation errors: {:?}", errors.lock().unwrap());
    // The geometry volume grows with the RSMs bound: eight of them do not fit where one does
    // (with the propagation transport, whose largest buffers are smaller than the sweep's bin
    // transmittance, which outgrows eight RSMs' geometry volume).
    let settings = Settings { transport: lpv::Transport::Propagation, lookup_basis: lpv::LookupBasis::Sh, ..settings };
    let (device, _) = device_with_buffer_limit(largest_buffer(&settings, &probe, 1).1);
    let eight = Lpv::check_limits(&device, &settings, 256, 64, 64, 8);
    assert!(
        matches!(eight, Err(LpvError::BufferTooLarge { label: "lpv.geometry.volume", .. })),
        "{:?}",
        eight.map_err(|e| e.to_string())
    );
}
