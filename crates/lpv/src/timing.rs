//! GPU pass timing from timestamp queries, one begin/end pair per pass, read back without
//! waiting for the GPU.
//!
//! Timestamp queries are an optional feature: without `TIMESTAMP_QUERY`, [`GpuTimer::new`]
//! returns `None` and passes run untimed.
//!
//! A frame's timestamps are copied into one of [`GpuTimer::FRAMES_IN_FLIGHT`] readback buffers,
//! so the CPU can record the next frames while the GPU finishes this one:
//!
//! ```text
//! let mut timer = GpuTimer::new(&device, &queue, 64).expect("TIMESTAMP_QUERY");
//! for _ in 0..frames {
//!     timer.begin_frame();                       // picks the next readback slot
//!     // ... passes with timer.compute("lpv.propagate") / timer.render("render.gbuffer") ...
//!     timer.resolve(&mut encoder);               // after the last timed pass
//!     queue.submit([encoder.finish()]);
//!     for frame in timer.poll()? { /* frames the GPU has finished, oldest first */ }
//! }
//! for frame in timer.finish()? { /* the rest, waits for the GPU */ }
//! ```
//!
//! `begin_frame` waits only when every slot still holds a frame the GPU has not finished (the
//! CPU is [`GpuTimer::FRAMES_IN_FLIGHT`] frames ahead); the frames it waits for are kept and
//! returned by the next `poll` or `finish`.

use std::cell::Cell;
use std::collections::VecDeque;
use std::sync::mpsc;

/// Collects the spans of the frames in flight; see the module documentation for the loop.
pub struct GpuTimer {
    device: wgpu::Device,
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    slots: Vec<Slot>,
    /// The slot of the frame being recorded.
    current: usize,
    /// Frames begun so far: orders the slots' results.
    frame_count: u64,
    capacity: u32,
    labels: Vec<&'static str>,
    /// Frames read back but not yet returned, oldest first.
    done: VecDeque<FrameTimes>,
    /// Set by [`GpuTimer::resolve`]: the current frame's labels go to its slot once it is
    /// submitted (a `Cell` so that `resolve` takes `&self`, as a recorded command does).
    resolved: Cell<bool>,
    period_ns: f64,
}

struct Slot {
    readback: wgpu::Buffer,
    state: SlotState,
}

enum SlotState {
    Free,
    /// The resolve is recorded; mapped once the caller has submitted it.
    Resolved {
        frame: u64,
        labels: Vec<&'static str>,
    },
    /// `map_async` requested; the receiver gets its result.
    Mapping {
        frame: u64,
        labels: Vec<&'static str>,
        rx: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
    },
}

/// One timed pass: its label and GPU time in milliseconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    pub label: &'static str,
    pub ms: f64,
}

/// A frame's spans, and the whole frame from the first pass's start to the last pass's end.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTimes {
    pub spans: Vec<Span>,
    pub frame_ms: f64,
}

impl GpuTimer {
    /// Readback buffers, so frames whose timestamps are not read yet: the GPU may run this many
    /// frames behind the CPU before [`GpuTimer::begin_frame`] waits. Three is what a swap
    /// chain's triple buffering keeps in flight.
    pub const FRAMES_IN_FLIGHT: usize = 3;

    /// `None` when the device was created without `Features::TIMESTAMP_QUERY`. `max_spans`:
    /// timed passes per frame; later ones in a frame run untimed.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, max_spans: u32) -> Option<Self> {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let count = 2 * max_spans.max(1);
        let query_set = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("timing.queries"),
            ty: wgpu::QueryType::Timestamp,
            count,
        });
        let bytes = count as u64 * wgpu::QUERY_SIZE as u64;
        // The GPU runs submissions in order, so one query set and one resolve buffer serve
        // every frame: a frame's resolve and copy finish before the next frame's passes start.
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timing.resolve"),
            size: bytes,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let slots = (0..Self::FRAMES_IN_FLIGHT)
            .map(|i| Slot {
                readback: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(&format!("timing.readback.{i}")),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                state: SlotState::Free,
            })
            .collect();
        Some(Self {
            device: device.clone(),
            query_set,
            resolve,
            slots,
            current: Self::FRAMES_IN_FLIGHT - 1,
            frame_count: 0,
            capacity: max_spans,
            labels: Vec::new(),
            done: VecDeque::new(),
            resolved: Cell::new(false),
            period_ns: queue.get_timestamp_period() as f64,
        })
    }

    /// Start a frame in the next readback slot. The previous frame's encoder must have been
    /// submitted. Waits for the GPU only if that slot's frame is still unfinished.
    pub fn begin_frame(&mut self) {
        self.take_resolved();
        self.labels.clear();
        self.current = (self.current + 1) % self.slots.len();
        self.frame_count += 1;
        if !matches!(self.slots[self.current].state, SlotState::Free) {
            self.request_maps();
            let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
            // A failed map loses that frame's times only; the next poll reports nothing for it.
            let _ = self.collect();
        }
    }

    fn next(&mut self, label: &'static str) -> Option<u32> {
        if self.labels.len() as u32 >= self.capacity {
            return None;
        }
        self.labels.push(label);
        Some(2 * (self.labels.len() as u32 - 1))
    }

    pub fn compute(&mut self, label: &'static str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let i = self.next(label)?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    pub fn render(&mut self, label: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let i = self.next(label)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Record the copy of this frame's timestamps into its slot; call once, after the last
    /// timed pass, and submit the encoder before the next `poll`, `begin_frame` or `finish`.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let n = 2 * self.labels.len() as u32;
        if n == 0 {
            return;
        }
        let readback = &self.slots[self.current].readback;
        encoder.resolve_query_set(&self.query_set, 0..n, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, readback, 0, n as u64 * wgpu::QUERY_SIZE as u64);
        self.resolved.set(true);
    }

    /// The resolved current frame into its slot, to be mapped.
    fn take_resolved(&mut self) {
        if self.resolved.replace(false) {
            let labels = std::mem::take(&mut self.labels);
            self.slots[self.current].state = SlotState::Resolved { frame: self.frame_count, labels };
        }
    }

    /// The frames the GPU has finished since the last call, oldest first; never waits.
    pub fn poll(&mut self) -> Result<Vec<FrameTimes>, wgpu::BufferAsyncError> {
        self.request_maps();
        let _ = self.device.poll(wgpu::PollType::Poll);
        self.collect()?;
        Ok(self.done.drain(..).collect())
    }

    /// Wait for every frame in flight; returns the frames not yet returned, oldest first.
    pub fn finish(&mut self) -> Result<Vec<FrameTimes>, wgpu::BufferAsyncError> {
        self.request_maps();
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        self.collect()?;
        Ok(self.done.drain(..).collect())
    }

    /// Wait for the GPU and return the latest frame (earlier unreturned frames are dropped);
    /// for a single timed frame. A loop over frames uses [`GpuTimer::poll`] instead.
    pub fn read(&mut self, _device: &wgpu::Device) -> Result<FrameTimes, wgpu::BufferAsyncError> {
        let frames = self.finish()?;
        Ok(frames.into_iter().last().unwrap_or(FrameTimes { spans: Vec::new(), frame_ms: 0.0 }))
    }

    /// `map_async` on every resolved slot (their frames are submitted by now).
    fn request_maps(&mut self) {
        self.take_resolved();
        for slot in &mut self.slots {
            if let SlotState::Resolved { .. } = slot.state {
                let SlotState::Resolved { frame, labels } = std::mem::replace(&mut slot.state, SlotState::Free) else {
                    unreachable!("matched Resolved above")
                };
                let (tx, rx) = mpsc::channel();
                let bytes = 2 * labels.len() as u64 * wgpu::QUERY_SIZE as u64;
                slot.readback.slice(0..bytes).map_async(wgpu::MapMode::Read, move |r| {
                    let _ = tx.send(r);
                });
                slot.state = SlotState::Mapping { frame, labels, rx };
            }
        }
    }

    /// Move the slots whose maps have completed into `done`, in frame order.
    fn collect(&mut self) -> Result<(), wgpu::BufferAsyncError> {
        let mut finished: Vec<(u64, FrameTimes)> = Vec::new();
        let mut error = None;
        for slot in &mut self.slots {
            let SlotState::Mapping { rx, .. } = &slot.state else { continue };
            let result = match rx.try_recv() {
                Ok(r) => r,
                Err(mpsc::TryRecvError::Empty) => continue,
                Err(mpsc::TryRecvError::Disconnected) => Err(wgpu::BufferAsyncError),
            };
            let SlotState::Mapping { frame, labels, .. } = std::mem::replace(&mut slot.state, SlotState::Free) else {
                unreachable!("matched Mapping above")
            };
            if let Err(e) = result {
                error = Some(e);
                continue;
            }
            let bytes = 2 * labels.len() as u64 * wgpu::QUERY_SIZE as u64;
            let ticks: Option<Vec<u64>> =
                slot.readback.slice(0..bytes).get_mapped_range().ok().map(|view| bytemuck::cast_slice(&view).to_vec());
            slot.readback.unmap();
            match ticks {
                Some(t) => finished.push((frame, frame_times(&labels, &t, self.period_ns))),
                None => error = Some(wgpu::BufferAsyncError),
            }
        }
        finished.sort_by_key(|(f, _)| *f);
        self.done.extend(finished.into_iter().map(|(_, t)| t));
        error.map_or(Ok(()), Err)
    }
}

/// Spans from begin/end tick pairs, and the frame from the first begin to the last end.
fn frame_times(labels: &[&'static str], ticks: &[u64], period_ns: f64) -> FrameTimes {
    let ms = |t: u64| t as f64 * period_ns * 1e-6;
    let spans = labels
        .iter()
        .enumerate()
        .map(|(i, &label)| Span { label, ms: ms(ticks[2 * i + 1].saturating_sub(ticks[2 * i])) })
        .collect();
    let first = ticks.iter().step_by(2).copied().min().unwrap_or(0);
    let last = ticks.iter().skip(1).step_by(2).copied().max().unwrap_or(0);
    FrameTimes { spans, frame_ms: ms(last.saturating_sub(first)) }
}

/// Median of a non-empty set of samples (NaN when empty).
pub fn median(samples: &mut [f64]) -> f64 {
    percentile(samples, 0.5)
}

/// The `q`-quantile (0..1) of a set of samples, interpolated linearly between the two nearest
/// ranks (NaN when empty); `q = 0.5` is the median.
pub fn percentile(samples: &mut [f64], q: f64) -> f64 {
    samples.sort_by(|a, b| a.total_cmp(b));
    let n = samples.len();
    if n == 0 {
        return f64::NAN;
    }
    let x = q.clamp(0.0, 1.0) * (n - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    samples[lo] + (samples[hi] - samples[lo]) * (x - lo as f64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(super::median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn percentiles_interpolate_between_ranks() {
        let mut v: Vec<f64> = (0..=10).rev().map(f64::from).collect();
        assert_eq!(super::percentile(&mut v, 0.1), 1.0);
        assert_eq!(super::percentile(&mut v, 0.9), 9.0);
        assert_eq!(super::percentile(&mut [2.0, 4.0], 0.25), 2.5);
        assert!(super::percentile(&mut [], 0.5).is_nan());
    }
}
