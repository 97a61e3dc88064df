//! The dashboard's state, apart from drawing: the devices as the last tap update shows them,
//! when each was last heard, the plotted histories (bounded), the selection, the table's order
//! and filter, the link's history and the daemon's notices. Everything here is driven by
//! [`DashboardState::ingest`] and the user's actions, so that it can be tested without a window.

use std::cmp::Ordering;
use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::{Duration, Instant};

use daemon::{DeviceState, NoticeKind, TapUpdate};

use crate::history::DeviceHistory;
use crate::ring::{Ring, Timed};

/// A device with no new packet for this long is stale.
pub const STALE_AFTER: Duration = Duration::from_secs(1);
/// Devices whose samples are kept for plotting (the selected ones first): bounded memory at a
/// thousand devices (≈ 1.2 MB per device at 640 Hz).
pub const MAX_HISTORIES: usize = 32;
/// Link history kept: 10 min of updates at 25 a second.
pub const LINK_KEPT: usize = 15_000;
/// Notices kept.
pub const NOTICES_KEPT: usize = 500;

/// A column the device table can be sorted by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SortKey {
    /// Receiver, then address.
    Device,
    /// Where the receiver's bytes come from.
    Source,
    /// Sample rate.
    Rate,
    /// Packets per second.
    PacketsPerS,
    /// Share of packets lost.
    LostPct,
    /// Packets the receiver rejected for a bad CRC.
    CrcRejected,
    /// Last RSSI.
    Rssi,
    /// Last link quality.
    Lqi,
    /// Last MCU temperature.
    Temperature,
    /// Clock drift.
    Drift,
    /// Calibrated or not.
    Calibrated,
    /// Tracked or not.
    Tracking,
    /// When it was last heard.
    LastSeen,
}

/// The table's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Sort {
    /// By what.
    pub key: SortKey,
    /// Largest first.
    pub descending: bool,
}

impl Default for Sort {
    fn default() -> Self {
        Self {
            key: SortKey::Device,
            descending: false,
        }
    }
}

/// The link's totals at one update (all devices).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPoint {
    /// The update's time, s on the daemon's clock.
    pub t: f64,
    /// Packets accepted.
    pub packets: u64,
    /// Packets missing from the sequence numbers.
    pub lost: u64,
    /// Packets rejected for a bad CRC (sum over receivers).
    pub crc_rejected: u64,
    /// Samples cut from tap updates (over the per-device bound).
    pub samples_cut: u64,
    /// Tap updates this dashboard lost (its queue was full).
    pub tap_lost: u64,
}

impl Timed for LinkPoint {
    fn t(&self) -> f64 {
        self.t
    }
}

/// A notice of the daemon as the dashboard shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct NoticeLine {
    /// When it came, s on the daemon's clock (the last update's time).
    pub at_s: f64,
    /// What it is about.
    pub kind: NoticeKind,
    /// Its text.
    pub text: String,
}

/// Whether a notice says a source went away or could not be reached.
pub fn is_disconnect(text: &str) -> bool {
    const WORDS: [&str; 7] = [
        "closed",
        "retrying",
        "reopening",
        "cannot connect",
        "cannot bind",
        "no such device",
        "failed",
    ];
    let t = text.to_ascii_lowercase();
    WORDS.iter().any(|w| t.contains(w))
}

#[derive(Debug, Clone)]
struct Activity {
    packets: u64,
    changed: Instant,
}

/// Everything the dashboard knows and the user chose, apart from how it is drawn.
#[derive(Debug)]
pub struct DashboardState {
    latest: Option<Arc<TapUpdate>>,
    activity: Vec<Activity>,
    filter_keys: Vec<String>,
    histories: Vec<(u32, DeviceHistory)>,
    /// Per device: its index in `histories`.
    history_of: Vec<Option<usize>>,
    selected: BTreeSet<u32>,
    sort: Sort,
    filter: String,
    order: Vec<u32>,
    order_dirty: bool,
    paused: bool,
    newest_t: Option<f64>,
    /// Tap updates received.
    pub updates: u64,
    /// Updates missed, from the jumps in their sequence numbers.
    pub updates_missed: u64,
    /// The run's last update came.
    pub ended: bool,
    /// Link totals over time.
    pub link: Ring<LinkPoint>,
    /// The daemon's notices, oldest first.
    pub notices: Ring<NoticeLine>,
    tap_lost: u64,
    last_update_at: Option<Instant>,
}

impl Default for DashboardState {
    fn default() -> Self {
        Self::new()
    }
}

impl DashboardState {
    /// Nothing heard yet.
    pub fn new() -> Self {
        Self {
            latest: None,
            activity: Vec::new(),
            filter_keys: Vec::new(),
            histories: Vec::new(),
            history_of: Vec::new(),
            selected: BTreeSet::new(),
            sort: Sort::default(),
            filter: String::new(),
            order: Vec::new(),
            order_dirty: true,
            paused: false,
            newest_t: None,
            updates: 0,
            updates_missed: 0,
            ended: false,
            link: Ring::new(LINK_KEPT),
            notices: Ring::new(NOTICES_KEPT),
            tap_lost: 0,
            last_update_at: None,
        }
    }

    /// Takes one tap update, received at `now`.
    pub fn ingest(&mut self, update: &Arc<TapUpdate>, now: Instant) {
        if let Some(prev) = &self.latest {
            self.updates_missed += update.seq.saturating_sub(prev.seq + 1);
        }
        self.updates += 1;
        self.ended |= update.last;
        self.last_update_at = Some(now);
        let n = update.devices.len();
        if n != self.activity.len() {
            self.order_dirty = true;
        }
        for (i, d) in update.devices.iter().enumerate() {
            match self.activity.get_mut(i) {
                Some(a) if d.packets > a.packets => {
                    a.packets = d.packets;
                    a.changed = now;
                }
                Some(_) => {}
                None => {
                    self.activity.push(Activity {
                        packets: d.packets,
                        changed: now,
                    });
                    self.filter_keys.push(filter_key(d));
                    self.history_of.push(None);
                }
            }
        }
        // Devices heard first get a history while there is room, so that the first ones
        // clicked already have something to show.
        for i in 0..n {
            if self.histories.len() >= MAX_HISTORIES {
                break;
            }
            if self.history_of[i].is_none() {
                self.attach_history(i as u32, update.devices[i].sample_rate_hz);
            }
        }
        if !self.paused {
            self.record(update);
        }
        self.link.push(link_point(update, self.tap_lost));
        self.latest = Some(update.clone());
        if !matches!(self.sort.key, SortKey::Device | SortKey::Source) || self.order_dirty {
            self.order_dirty = true;
        }
    }

    fn record(&mut self, update: &TapUpdate) {
        for s in &update.samples {
            if let Some(h) = self.history_mut(s.device) {
                h.sample(s);
            }
            self.newest_t = Some(
                self.newest_t
                    .map_or(s.host_time_s, |t| t.max(s.host_time_s)),
            );
        }
        for p in &update.poses {
            if let Some(h) = self.history_mut(p.device) {
                h.pose(p);
            }
        }
        for (device, h) in &mut self.histories {
            let device = *device;
            if let Some(d) = update.devices.get(device as usize) {
                h.reading(d);
            }
        }
    }

    fn history_mut(&mut self, device: u32) -> Option<&mut DeviceHistory> {
        let i = (*self.history_of.get(device as usize)?)?;
        Some(&mut self.histories[i].1)
    }

    fn attach_history(&mut self, device: u32, rate_hz: f64) {
        let Some(slot) = self.history_of.get(device as usize) else {
            return;
        };
        if slot.is_some() {
            return;
        }
        if self.histories.len() < MAX_HISTORIES {
            self.history_of[device as usize] = Some(self.histories.len());
            self.histories.push((device, DeviceHistory::new(rate_hz)));
            return;
        }
        // Full: reuse the history of a device that is not selected.
        let Some(victim) = self
            .histories
            .iter()
            .position(|(d, _)| !self.selected.contains(d))
        else {
            return;
        };
        let old = self.histories[victim].0;
        self.history_of[old as usize] = None;
        self.histories[victim] = (device, DeviceHistory::new(rate_hz));
        self.history_of[device as usize] = Some(victim);
    }

    /// The dashboard's own subscription lost this many updates so far (shown, and kept in the
    /// link history).
    pub fn set_tap_lost(&mut self, lost: u64) {
        self.tap_lost = lost;
    }

    /// Tap updates this dashboard lost.
    pub fn tap_lost(&self) -> u64 {
        self.tap_lost
    }

    /// Takes a notice of the daemon.
    pub fn notice(&mut self, kind: NoticeKind, text: String) {
        let at_s = self.latest.as_ref().map_or(0.0, |u| u.host_time_s);
        self.notices.push(NoticeLine { at_s, kind, text });
    }

    /// The last update.
    pub fn latest(&self) -> Option<&Arc<TapUpdate>> {
        self.latest.as_ref()
    }

    /// When the last update came.
    pub fn last_update_at(&self) -> Option<Instant> {
        self.last_update_at
    }

    /// Every device heard, indexed as in the tap.
    pub fn devices(&self) -> &[DeviceState] {
        self.latest.as_ref().map_or(&[], |u| &u.devices)
    }

    /// Device `i`.
    pub fn device(&self, i: u32) -> Option<&DeviceState> {
        self.devices().get(i as usize)
    }

    /// How long device `i` has gone without a new packet at `now`.
    pub fn silent_for(&self, i: u32, now: Instant) -> Option<Duration> {
        self.activity
            .get(i as usize)
            .map(|a| now.saturating_duration_since(a.changed))
    }

    /// Whether device `i` had no new packet for [`STALE_AFTER`] at `now`.
    pub fn is_stale(&self, i: u32, now: Instant) -> bool {
        self.silent_for(i, now).is_some_and(|d| d >= STALE_AFTER)
    }

    /// Devices stale at `now`.
    pub fn stale_count(&self, now: Instant) -> usize {
        (0..self.activity.len() as u32)
            .filter(|&i| self.is_stale(i, now))
            .count()
    }

    // --- selection ---

    /// The selected devices.
    pub fn selected(&self) -> &BTreeSet<u32> {
        &self.selected
    }

    /// Selects `i` alone.
    pub fn select_only(&mut self, i: u32) {
        self.selected.clear();
        self.select(i);
    }

    /// Adds `i` to the selection or takes it out.
    pub fn toggle_selected(&mut self, i: u32) {
        if !self.selected.remove(&i) {
            self.select(i);
        }
    }

    fn select(&mut self, i: u32) {
        if self.device(i).is_none() {
            return;
        }
        self.selected.insert(i);
        let rate = self.device(i).map_or(640.0, |d| d.sample_rate_hz);
        self.attach_history(i, rate);
    }

    /// Selects every device the filter lets through (as many as have histories).
    pub fn select_all_shown(&mut self) {
        let rows = self.rows().to_vec();
        self.selected.clear();
        for i in rows.into_iter().take(MAX_HISTORIES) {
            self.select(i);
        }
    }

    /// Clears the selection.
    pub fn clear_selection(&mut self) {
        self.selected.clear();
    }

    /// The device the single-device views (orientation) follow: the first selected, else the
    /// first heard.
    pub fn focus(&self) -> Option<u32> {
        self.selected
            .first()
            .copied()
            .or_else(|| (!self.devices().is_empty()).then_some(0))
    }

    /// The devices the plots show: the selected ones, else the first heard.
    pub fn plotted(&self) -> Vec<u32> {
        if self.selected.is_empty() {
            self.focus().into_iter().collect()
        } else {
            self.selected.iter().copied().collect()
        }
    }

    /// Device `i`'s history, if it has one.
    pub fn history(&self, i: u32) -> Option<&DeviceHistory> {
        let h = (*self.history_of.get(i as usize)?)?;
        Some(&self.histories[h].1)
    }

    /// Devices with a history.
    pub fn histories(&self) -> usize {
        self.histories.len()
    }

    // --- pause ---

    /// Whether the plots are frozen (the table keeps going).
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Freezes or resumes the plots.
    pub fn set_paused(&mut self, paused: bool) {
        self.paused = paused;
    }

    /// Newest sample time plotted, s (the plots' right edge).
    pub fn newest_t(&self) -> Option<f64> {
        self.newest_t
    }

    /// Drops every plotted history (the table stays).
    pub fn clear_histories(&mut self) {
        for (_, h) in &mut self.histories {
            h.clear();
        }
        self.newest_t = None;
    }

    /// Starts the plots, tracks and link history over (a replay's head went back): the next
    /// update refills them. The table and the selection stay.
    pub fn rewind(&mut self) {
        self.clear_histories();
        self.link.clear();
    }

    // --- table ---

    /// The table's order.
    pub fn sort(&self) -> Sort {
        self.sort
    }

    /// Sorts by `key`; the same key again reverses the order.
    pub fn sort_by(&mut self, key: SortKey) {
        if self.sort.key == key {
            self.sort.descending = !self.sort.descending;
        } else {
            self.sort = Sort {
                key,
                descending: false,
            };
        }
        self.order_dirty = true;
    }

    /// Sets the order outright.
    pub fn set_sort(&mut self, sort: Sort) {
        self.sort = sort;
        self.order_dirty = true;
    }

    /// The filter text.
    pub fn filter(&self) -> &str {
        &self.filter
    }

    /// Shows only the devices whose receiver, address or source contain every word of `text`
    /// (case-insensitive).
    pub fn set_filter(&mut self, text: &str) {
        if self.filter != text {
            self.filter = text.to_string();
            self.order_dirty = true;
        }
    }

    /// The table's rows: device indices, filtered and sorted.
    pub fn rows(&mut self) -> &[u32] {
        if self.order_dirty {
            self.order_dirty = false;
            let words: Vec<String> = self
                .filter
                .split_whitespace()
                .map(str::to_lowercase)
                .collect();
            let devices = self.devices();
            let mut order: Vec<u32> = (0..devices.len() as u32)
                .filter(|&i| {
                    let key = &self.filter_keys[i as usize];
                    words.iter().all(|w| key.contains(w.as_str()))
                })
                .collect();
            let sort = self.sort;
            order.sort_by(|&a, &b| {
                let (da, db) = (&devices[a as usize], &devices[b as usize]);
                let o = compare(sort.key, da, db);
                let o = if sort.descending { o.reverse() } else { o };
                o.then((da.receiver, da.address).cmp(&(db.receiver, db.address)))
            });
            self.order = order;
        }
        &self.order
    }
}

fn filter_key(d: &DeviceState) -> String {
    format!(
        "{}/{} {} r{} a{}",
        d.receiver, d.address, d.stream_label, d.receiver, d.address
    )
    .to_lowercase()
}

/// Lost share of device `d`'s packets, % (`None` before any packet).
pub fn lost_pct(d: &DeviceState) -> Option<f64> {
    let all = d.packets + d.packets_lost;
    (all > 0).then(|| d.packets_lost as f64 * 100.0 / all as f64)
}

fn cmp_opt(a: Option<f64>, b: Option<f64>) -> Ordering {
    // Unknown values sort after every known one, whichever the direction of the column.
    match (a, b) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => Ordering::Less,
        (None, Some(_)) => Ordering::Greater,
        (None, None) => Ordering::Equal,
    }
}

fn compare(key: SortKey, a: &DeviceState, b: &DeviceState) -> Ordering {
    match key {
        SortKey::Device => (a.receiver, a.address).cmp(&(b.receiver, b.address)),
        SortKey::Source => a.stream_label.cmp(&b.stream_label),
        SortKey::Rate => a.sample_rate_hz.total_cmp(&b.sample_rate_hz),
        SortKey::PacketsPerS => cmp_opt(a.packets_per_s, b.packets_per_s),
        SortKey::LostPct => cmp_opt(lost_pct(a), lost_pct(b)),
        SortKey::CrcRejected => a.receiver_crc_rejected.cmp(&b.receiver_crc_rejected),
        SortKey::Rssi => cmp_opt(a.rssi_dbm, b.rssi_dbm),
        SortKey::Lqi => a.lqi.cmp(&b.lqi),
        SortKey::Temperature => cmp_opt(a.temp_mcu_c, b.temp_mcu_c),
        SortKey::Drift => cmp_opt(a.drift_ppm, b.drift_ppm),
        SortKey::Calibrated => a.calibrated.cmp(&b.calibrated),
        SortKey::Tracking => a.tracking.cmp(&b.tracking),
        SortKey::LastSeen => cmp_opt(a.last_seen_s, b.last_seen_s),
    }
}

fn link_point(u: &TapUpdate, tap_lost: u64) -> LinkPoint {
    let mut p = LinkPoint {
        t: u.host_time_s,
        packets: 0,
        lost: 0,
        crc_rejected: 0,
        samples_cut: u.samples_cut,
        tap_lost,
    };
    // The CRC counter is the receiver's, shared by its devices: counted once per receiver.
    let mut receivers = BTreeSet::new();
    for d in &u.devices {
        p.packets += d.packets;
        p.lost += d.packets_lost;
        if receivers.insert(d.receiver) {
            p.crc_rejected += d.receiver_crc_rejected.unwrap_or(0);
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Fleet;

    fn fed(devices: u32, updates: usize, t0: Instant) -> (DashboardState, Fleet) {
        let mut s = DashboardState::new();
        let mut f = Fleet::new(devices, 640.0);
        for k in 0..updates {
            s.ingest(&f.next_update(), t0 + Duration::from_millis(40 * k as u64));
        }
        (s, f)
    }

    #[test]
    fn a_device_without_a_new_packet_for_a_second_turns_stale_and_back() {
        let t0 = Instant::now();
        let (mut s, mut f) = fed(3, 10, t0);
        let t = t0 + Duration::from_millis(400);
        assert_eq!(s.stale_count(t), 0);
        f.silent[1] = true;
        // Updates keep coming, device 1's counters stop.
        for k in 10..50 {
            s.ingest(&f.next_update(), t0 + Duration::from_millis(40 * k));
        }
        let now = t0 + Duration::from_millis(40 * 49);
        assert!(s.is_stale(1, now), "silent for {:?}", s.silent_for(1, now));
        assert!(!s.is_stale(0, now) && !s.is_stale(2, now));
        // Just under a second is not stale yet.
        let changed = t0 + Duration::from_millis(40 * 9);
        assert!(!s.is_stale(1, changed + Duration::from_millis(999)));
        assert!(s.is_stale(1, changed + Duration::from_millis(1000)));
        // Without any update at all, every device turns stale.
        assert_eq!(s.stale_count(now + Duration::from_secs(2)), 3);
        f.silent[1] = false;
        s.ingest(&f.next_update(), now + Duration::from_millis(40));
        assert!(!s.is_stale(1, now + Duration::from_millis(40)));
    }

    #[test]
    fn the_table_sorts_by_any_column_both_ways_and_filters() {
        let t0 = Instant::now();
        let (mut s, _) = fed(12, 3, t0);
        assert_eq!(s.rows(), (0..12).collect::<Vec<_>>().as_slice());
        s.sort_by(SortKey::Rssi);
        let rssi: Vec<f64> = s
            .rows()
            .to_vec()
            .iter()
            .map(|&i| s.device(i).unwrap().rssi_dbm.unwrap())
            .collect();
        assert!(rssi.windows(2).all(|w| w[0] <= w[1]), "{rssi:?}");
        s.sort_by(SortKey::Rssi);
        assert!(s.sort().descending);
        let first = s.rows()[0];
        assert_eq!(s.device(first).unwrap().rssi_dbm, Some(-60.0));
        s.sort_by(SortKey::LostPct);
        let lost: Vec<f64> = s
            .rows()
            .to_vec()
            .iter()
            .map(|&i| lost_pct(s.device(i).unwrap()).unwrap())
            .collect();
        assert!(lost.windows(2).all(|w| w[0] <= w[1]), "{lost:?}");
        // "0/1" matches 0/1, 0/10 and 0/11.
        s.set_filter("0/1");
        assert_eq!(s.rows(), &[1, 10, 11]);
        s.set_filter("0/1 A10");
        assert_eq!(s.rows(), &[10]);
        s.set_filter("nothing-like-it");
        assert!(s.rows().is_empty());
        s.set_filter("");
        assert_eq!(s.rows().len(), 12);
    }

    #[test]
    fn unknown_values_sort_last_both_ways() {
        let a = Some(1.0);
        assert_eq!(cmp_opt(a, None), Ordering::Less);
        assert_eq!(cmp_opt(None, a), Ordering::Greater);
    }

    #[test]
    fn histories_are_bounded_and_follow_the_selection() {
        let t0 = Instant::now();
        let (mut s, mut f) = fed(40, 2, t0);
        assert_eq!(s.histories(), MAX_HISTORIES);
        assert!(s.history(35).is_none());
        s.select_only(35);
        assert!(s.history(35).is_some(), "a selected device gets a history");
        assert_eq!(s.histories(), MAX_HISTORIES);
        // 70 s of data: each ring holds at most the longest window.
        for k in 0..(70 * 25) {
            s.ingest(&f.next_update(), t0 + Duration::from_millis(40 * k));
        }
        let h = s.history(35).unwrap();
        assert_eq!(h.imu.len(), h.imu.capacity());
        assert_eq!(h.imu.capacity(), 38_400);
        let span = h.imu.last().unwrap().t - h.imu.iter().next().unwrap().t;
        assert!((59.9..=60.0).contains(&span), "{span}");
        assert!(h.aux.len() <= crate::history::AUX_KEPT);
        assert!(h.path_xy_m > 0.0);
        assert!(!h.steps.is_empty());
    }

    #[test]
    fn pausing_freezes_the_plots_but_not_the_table() {
        let t0 = Instant::now();
        let (mut s, mut f) = fed(2, 5, t0);
        let n = s.history(0).unwrap().imu.len();
        let newest = s.newest_t();
        s.set_paused(true);
        s.ingest(&f.next_update(), t0 + Duration::from_millis(400));
        assert_eq!(s.history(0).unwrap().imu.len(), n);
        assert_eq!(s.newest_t(), newest);
        assert_eq!(s.updates, 6);
        let packets = s.device(0).unwrap().packets;
        s.set_paused(false);
        s.ingest(&f.next_update(), t0 + Duration::from_millis(440));
        assert!(s.history(0).unwrap().imu.len() > n);
        assert!(s.device(0).unwrap().packets > packets);
    }

    #[test]
    fn missed_updates_are_counted_from_the_sequence() {
        let t0 = Instant::now();
        let mut s = DashboardState::new();
        let mut f = Fleet::new(1, 640.0);
        s.ingest(&f.next_update(), t0);
        f.next_update();
        f.next_update();
        s.ingest(&f.next_update(), t0);
        assert_eq!(s.updates_missed, 2);
    }

    #[test]
    fn link_points_count_a_receivers_crc_once() {
        let t0 = Instant::now();
        let mut f = Fleet::new(4, 640.0);
        f.per_receiver = 2;
        let mut s = DashboardState::new();
        for _ in 0..10 {
            s.ingest(&f.next_update(), t0);
        }
        let u = s.latest().unwrap().clone();
        let p = s.link.last().unwrap();
        let crc0 = u.devices[0].receiver_crc_rejected.unwrap();
        let crc2 = u.devices[2].receiver_crc_rejected.unwrap();
        assert_eq!(p.crc_rejected, crc0 + crc2);
        assert_eq!(p.packets, u.devices.iter().map(|d| d.packets).sum::<u64>());
    }

    #[test]
    fn disconnect_notices_are_told_apart() {
        assert!(is_disconnect(
            "/dev/ttyACM0: no such device (receiver unplugged?); retrying in 200ms"
        ));
        assert!(is_disconnect(
            "tcp 127.0.0.1:4000: closed: connection reset"
        ));
        assert!(!is_disconnect("/dev/ttyACM0: opened at 921600 baud"));
        assert!(!is_disconnect("listening on tcp 127.0.0.1:5000"));
    }
}
