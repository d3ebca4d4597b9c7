"""Independent DDS peer for the filament_qc node: Eclipse Cyclone DDS (PyPI `cyclonedds`).

Replays an MCAP recording (python `mcap`) into DDS the way a print cell would: the printing
path and the scanner transform first (transient local), then prints READY so the caller can
start the node (the latched path must reach a node that starts later), then every scan once the
node subscribes. It receives the node's FilamentArray, QualityReport, MarkerArray, diagnostics
and (with --clock) rosout, and writes them as JSON (--out) for the Rust test to compare with the
offline replay, with the publish-to-result latency of each scan. Every wait has a deadline. Run
only inside a network namespace with loopback (tests/ros_interop.rs does).

The node publishes /diagnostics every second from start-up: before the first scan is sent the
peer waits for a status saying what the node is "waiting" for (--out: before_scan), and it
matches a scan's status by its `last_scan_stamp_ns` value, not by header stamp (the header
carries the node clock).

With --clock the peer also publishes rosgraph_msgs/Clock on /clock at a fixed simulated time,
so a node with use_sim_time:=true stamps its logs with it.

A print cell's other conditions, each behind a flag:
- /tf in the recording (a scanner that moves between scans) goes out just before its scan;
- printing paths: the last one logged before the first scan is the latched one; a later one (a
  path republished mid-print) goes out just before the next scan, which is sent only once the
  node counts it (`paths_received` on /diagnostics);
- --may-fail: a scan whose status is an ERROR is recorded under "failed" (its stamp, level and
  message) instead of waiting for results, and the next scan is sent;
- --rosout: also receives /rosout (as --clock does) into the JSON;
- --late-inputs: READY before anything is published; every scan is sent first, and the path
  and transforms only 1.5 s later, so the node must hold the scans until they arrive;
- --incompatible: extra endpoints whose QoS can never match the node's (a best-effort scan
  writer, a volatile path writer, a transient-local reader of the volatile ~/face_points);
- --face-points: also receives ~/face_points and reports its fields and size;
- --linger S: stays on the domain until S seconds after start, so the caller can watch the
  node's log over a fixed time;
- --only-scan K: sends only the recording's K-th scan;
- --rejoin: a peer that comes back to a node already running (it has results, so its
  diagnostics no longer say "waiting"; that check is skipped);
- --restart: after the first scan's results prints RESTART and waits until the node has gone
  and a new one has subscribed (the caller restarts it), which must pick the latched path and
  transform up again, then sends the other scans;
- --cut-first: first sends a copy of the first scan cut short in transport (its data half as
  long as height * row_step says) and records the node's diagnostics about it under "cut";
- --rename-field-first OLD:NEW: first sends a copy of the first scan with its field OLD
  renamed NEW and records the node's diagnostics about it under "renamed";
- --empty-path-first: the latched path is first an empty one; the first status saying it was
  ignored is recorded under "empty_path", then the recording's path replaces it;
- --empty-path-between: an empty path replaces the latched one after the first scan's results
  (1 s before the next scan), which must be processed with the plan the node has;
- --burst N: instead of one scan at a time, N copies of the first scan (stamps 1 s apart)
  20 ms apart, faster than the node processes them; the first status whose counters account
  for all N (processed + failed + dropped by the queue) is recorded under "burst";
- --expect-failure: every scan is expected to fail (say, no transform to the design frame):
  for each, the distinct status messages while it is held and the status reporting it are
  recorded under "failures", instead of waiting for results.
"""

import argparse
import dataclasses
import json
import math
import struct
import sys
import time

from cyclonedds.core import Qos, Policy
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ros_types import (Clock, DiagnosticArray, FilamentArray, Header, Log, MarkerArray, Path, PointCloud2,
                       QualityReport, TFMessage, Time)

NODE = "/filament_qc"
SIM_TIME = (4242, 500_000_000)


def raw(cls, cdr):
    """A sample whose serialization is the recorded CDR (header included) as is: the recording
    is already what rmw puts on the wire, and cyclonedds-python encodes byte sequences slowly."""
    sample = cls()
    sample.serialize = lambda *args, **kwargs: cdr
    return sample


def stamp_of(cdr):
    """Header stamp of a recorded message whose first field is a std_msgs/Header."""
    sec, nsec = struct.unpack_from("<iI", cdr, 4)
    return sec, nsec


def read_recording(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out = {"/tf_static": [], "/printing_path": [], "/scan": [], "/tf": []}
        decoded_path = None
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/tf_static", "/printing_path"]):
            if channel.topic == "/printing_path":
                out[channel.topic].append((message.log_time, bytes(message.data)))
                decoded_path = decoded
            else:
                out[channel.topic].append(bytes(message.data))
        f.seek(0)
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(topics=["/scan", "/tf"]):
            out[channel.topic].append((message.log_time, bytes(message.data)))
    return out, decoded_path


def cloud_layout(body):
    """Where the parts of a recorded PointCloud2's CDR body (little endian, after the
    encapsulation header: CDR alignment counts from there) are: each field's (name, offset of
    the name's bytes) and the offset of the data's length."""

    def align(off, n):
        return (off + n - 1) // n * n

    off = 8  # stamp
    (n,) = struct.unpack_from("<I", body, off)
    off = align(off + 4 + n, 4) + 8  # frame_id, height, width
    (fields,) = struct.unpack_from("<I", body, off)
    off += 4
    names = []
    for _ in range(fields):
        (n,) = struct.unpack_from("<I", body, off)
        names.append((bytes(body[off + 4:off + 4 + n - 1]).decode(), off + 4))  # without its NUL
        off = align(off + 4 + n, 4) + 4 + 1  # name, offset, datatype
        off = align(off, 4) + 4  # count
    return names, align(off + 1, 4) + 8  # is_bigendian, point_step, row_step


def renamed_field(cdr, old, new, stamp_sec):
    """A recorded PointCloud2 with field `old` renamed `new` (as long) and the stamp's seconds
    replaced."""
    names, _ = cloud_layout(memoryview(cdr)[4:])
    out = bytearray(cdr)
    hits = [at for name, at in names if name == old]
    if len(new) != len(old) or len(hits) != 1:
        raise SystemExit(f"FAIL: cannot rename {old!r} to {new!r} in fields {[n for n, _ in names]}")
    out[4 + hits[0]:4 + hits[0] + len(old)] = new.encode()
    struct.pack_into("<i", out, 4, stamp_sec)
    return bytes(out)


def cut_cloud(cdr, stamp_sec):
    """A recorded PointCloud2 (CDR, little endian) with half its data dropped and the stamp's
    seconds replaced: height, width and row_step still describe the whole cloud."""
    body = memoryview(cdr)[4:]
    _, off = cloud_layout(body)
    (size,) = struct.unpack_from("<I", body, off)
    keep = size // 2
    out = bytearray(cdr[:4]) + bytearray(body[:off]) + struct.pack("<I", keep) + bytes(body[off + 4:off + 4 + keep])
    out += bytes(body[off + 4 + size:])  # is_dense
    struct.pack_into("<i", out, 4, stamp_sec)
    return bytes(out), size, keep


def to_plain(msg):
    if dataclasses.is_dataclass(msg):
        return {f.name: to_plain(getattr(msg, f.name)) for f in dataclasses.fields(msg)}
    if isinstance(msg, (list, tuple)):
        return [to_plain(v) for v in msg]
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if isinstance(msg, float) and math.isnan(msg):
        return None  # as serde_json writes NaN
    return msg


def wait_matched(what, writer, deadline_s):
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if writer.get_matched_subscriptions():
            return
        time.sleep(0.02)
    raise SystemExit(f"FAIL: the node never subscribed to {what} within {deadline_s} s")


class Inbox:
    """Takes samples from a reader into a list, stamping their arrival."""

    def __init__(self, reader):
        self.reader = reader
        self.items = []

    def poll(self):
        now = time.monotonic()
        for s in self.reader.take(N=50):
            # A writer that went away (a restarted node) leaves an instance-state change with
            # no data behind: not a message.
            if type(s).__name__ != "InvalidSample":
                self.items.append((now, s))

    def find(self, accept):
        for arrived, s in self.items:
            if accept(s):
                return arrived, s
        return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--recording", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--clock", action="store_true")
    ap.add_argument("--late-inputs", action="store_true")
    ap.add_argument("--incompatible", action="store_true")
    ap.add_argument("--face-points", action="store_true")
    ap.add_argument("--linger", type=float, default=0.0)
    ap.add_argument("--only-scan", type=int)
    ap.add_argument("--rejoin", action="store_true")
    ap.add_argument("--restart", action="store_true")
    ap.add_argument("--cut-first", action="store_true")
    ap.add_argument("--empty-path-first", action="store_true")
    ap.add_argument("--empty-path-between", action="store_true")
    ap.add_argument("--rename-field-first")
    ap.add_argument("--expect-failure", action="store_true")
    ap.add_argument("--burst", type=int)
    ap.add_argument("--may-fail", action="store_true")
    ap.add_argument("--rosout", action="store_true")
    args = ap.parse_args()
    started = time.monotonic()

    messages, path = read_recording(args.recording)
    if not messages["/scan"] or not messages["/printing_path"]:
        raise SystemExit(f"FAIL: {args.recording} lacks /scan or /printing_path")
    if args.only_scan is not None:
        messages["/scan"] = [messages["/scan"][args.only_scan]]
    first_scan_time = messages["/scan"][0][0]
    paths = messages["/printing_path"]
    latched_path = ([cdr for t, cdr in paths if t <= first_scan_time] or [paths[0][1]])[-1]
    pending_paths = [(t, cdr) for t, cdr in paths if t > first_scan_time]

    dp = DomainParticipant(0)
    reliable = Policy.Reliability.Reliable(duration(seconds=1))
    latched = Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
    tf_latched = Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(100))
    volatile = Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(2))

    path_t, scan_t = Topic(dp, "rt/printing_path", Path), Topic(dp, "rt/scan", PointCloud2)
    path_w = DataWriter(dp, path_t, qos=latched)
    tf_w = DataWriter(dp, Topic(dp, "rt/tf_static", TFMessage), qos=tf_latched)
    dyn_tf_w = DataWriter(dp, Topic(dp, "rt/tf", TFMessage), qos=Qos(reliable, Policy.History.KeepLast(100)))
    scan_w = DataWriter(dp, scan_t, qos=volatile)
    face_t = Topic(dp, f"rt{NODE}/face_points", PointCloud2)
    extra = []
    if args.incompatible:
        extra = [DataWriter(dp, scan_t, qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))),
                 DataWriter(dp, path_t, qos=Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(1))),
                 DataReader(dp, face_t, qos=latched)]
    inboxes = {
        "filaments": Inbox(DataReader(dp, Topic(dp, f"rt{NODE}/filaments", FilamentArray), qos=latched)),
        "quality": Inbox(DataReader(dp, Topic(dp, f"rt{NODE}/quality", QualityReport), qos=latched)),
        "markers": Inbox(DataReader(dp, Topic(dp, f"rt{NODE}/markers", MarkerArray), qos=latched)),
        "diagnostics": Inbox(DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray),
                                        qos=Qos(reliable, Policy.History.KeepLast(10)))),
    }
    if args.face_points:
        inboxes["face_points"] = Inbox(DataReader(dp, face_t, qos=Qos(reliable, Policy.History.KeepLast(1))))
    clock_w = None
    if args.clock:
        clock_w = DataWriter(dp, Topic(dp, "rt/clock", Clock), qos=Qos(Policy.Reliability.BestEffort,
                                                                         Policy.History.KeepLast(1)))
    if args.clock or args.rosout:
        inboxes["rosout"] = Inbox(DataReader(dp, Topic(dp, "rt/rosout", Log),
                                             qos=Qos(reliable, Policy.Durability.TransientLocal,
                                                     Policy.History.KeepLast(1000))))

    pending_tf = list(messages["/tf"])

    def publish_tf_until(log_time):
        """The recording's /tf messages logged up to log_time, in order."""
        while pending_tf and pending_tf[0][0] <= log_time:
            dyn_tf_w.write(raw(TFMessage, pending_tf.pop(0)[1]))

    def latest_count(key):
        """The newest value of counter `key` on /diagnostics (0 before any)."""
        inboxes["diagnostics"].poll()
        for _, s in reversed(inboxes["diagnostics"].items):
            for kv in (kv for st in s.status for kv in st.values if kv.key == key):
                return int(kv.value)
        return 0

    def publish_paths_until(log_time):
        """The recording's later printing paths logged up to log_time, one at a time: each is
        waited for until the node counts it."""
        while pending_paths and pending_paths[0][0] <= log_time:
            before = latest_count("paths_received")
            path_w.write(raw(Path, pending_paths.pop(0)[1]))
            deadline = time.monotonic() + args.timeout
            while latest_count("paths_received") <= before:
                if time.monotonic() > deadline:
                    raise SystemExit(f"FAIL: the node never counted the path published mid-print ({before} before)")
                time.sleep(0.05)
            print(f"printing path published mid-print: the node has {before + 1}", flush=True)

    def empty_path_msg():
        return Path(header=Header(stamp=Time(sec=1, nanosec=0), frame_id=path.header.frame_id), poses=[])

    def publish_inputs():
        # Latched: a node that starts later still gets them.
        for cdr in messages["/tf_static"]:
            tf_w.write(raw(TFMessage, cdr))
        if args.empty_path_first:
            path_w.write(empty_path_msg())
        else:
            path_w.write(raw(Path, latched_path))

    if not args.late_inputs:
        # Published before the node exists: only transient-local durability gets them to it.
        publish_inputs()
    print(f"READY path with {len(path.poses)} poses, {len(messages['/scan'])} scan(s)", flush=True)

    def tick_clock():
        if clock_w is not None:
            clock_w.write(Clock(clock=Time(sec=SIM_TIME[0], nanosec=SIM_TIME[1])))

    wait_matched("/scan", scan_w, args.timeout)
    wait_matched("/printing_path", path_w, args.timeout)
    wait_matched("/tf_static", tf_w, args.timeout)
    if messages["/tf"]:
        wait_matched("/tf", dyn_tf_w, args.timeout)
    if clock_w is not None:
        wait_matched("/clock", clock_w, args.timeout)
    end = time.monotonic() + 1.0  # let the latched path and transform arrive before the scan
    while time.monotonic() < end:
        tick_clock()
        time.sleep(0.05)

    def waiting(s):
        return any("waiting" in st.message for st in s.status)

    empty_path = None
    if args.empty_path_first:
        def ignored(s):
            return any("was ignored" in st.message for st in s.status)
        deadline = time.monotonic() + args.timeout
        while empty_path is None and time.monotonic() < deadline:
            inboxes["diagnostics"].poll()
            hit = inboxes["diagnostics"].find(ignored)
            if hit is not None:
                empty_path = {"level": hit[1].status[0].level, "message": hit[1].status[0].message}
            time.sleep(0.05)
        if empty_path is None:
            seen = sorted({st.message for _, s in inboxes["diagnostics"].items for st in s.status})
            raise SystemExit(f"FAIL: no status about the empty path within {args.timeout} s: {seen}")
        print(f"empty path: {empty_path['message']!r}", flush=True)
        path_w.write(raw(Path, latched_path))
        # From now on only statuses made once the recording's path is there count.
        inboxes["diagnostics"].items.clear()
        waiting_before = waiting
        waiting = lambda s: waiting_before(s) and not ignored(s)  # noqa: E731

    # The 1 s status, before any scan was sent: it must say what the node waits for (a node
    # this peer rejoins has results already, so any status will do).
    deadline = time.monotonic() + args.timeout
    before = None
    if args.rejoin:
        waiting = lambda s: True  # noqa: E731
    while before is None and time.monotonic() < deadline:
        tick_clock()
        inboxes["diagnostics"].poll()
        before = inboxes["diagnostics"].find(waiting)
        time.sleep(0.05)
    if before is None:
        seen = [st.message for _, s in inboxes["diagnostics"].items for st in s.status]
        raise SystemExit(f"FAIL: no 'waiting' diagnostics before the first scan within {args.timeout} s: {seen}")
    print(f"before the first scan: {before[1].status[0].message!r}", flush=True)

    def stamped_as(stamp):
        def stamped(s):
            if isinstance(s, DiagnosticArray):
                # The status reporting this scan: its header carries the node clock, not the scan's.
                want = str(stamp[0] * 1_000_000_000 + stamp[1])
                return any(kv.key == "last_scan_stamp_ns" and kv.value == want for st in s.status for kv in st.values)
            header = s.header if hasattr(s, "header") else (s.markers[0].header if s.markers else None)
            return header is not None and (header.stamp.sec, header.stamp.nanosec) == stamp
        return stamped

    wanted = ["filaments", "quality", "markers", "diagnostics"] + (["face_points"] if args.face_points else [])

    def collect(stamp, sent):
        """The scan's results and latency; with --may-fail, ({"failed": its status}, None) if it failed."""
        got = {}
        accept = stamped_as(stamp)
        deadline = time.monotonic() + args.timeout
        while len(got) < len(wanted) and time.monotonic() < deadline:
            tick_clock()
            for name in wanted:
                inboxes[name].poll()
                if name not in got:
                    hit = inboxes[name].find(accept)
                    if hit is not None:
                        got[name] = hit
            status = got["diagnostics"][1].status[0] if "diagnostics" in got else None
            if args.may_fail and status is not None and status.level == 2:
                return {"failed": {"stamp": list(stamp), "level": status.level, "message": status.message}}, None
            time.sleep(0.005)
        missing = sorted(set(wanted) - set(got))
        if missing:
            raise SystemExit(f"FAIL: scan {stamp}: no {', '.join(missing)} within {args.timeout} s")
        latency = got["filaments"][0] - sent
        entry = {name: to_plain(msg) for name, (_, msg) in got.items() if name != "face_points"}
        if "face_points" in got:
            cloud = got["face_points"][1]
            entry["face_points"] = {"frame_id": cloud.header.frame_id, "width": cloud.width, "height": cloud.height,
                                    "point_step": cloud.point_step, "fields": [f.name for f in cloud.fields],
                                    "bytes": len(cloud.data)}
        return entry, latency

    results = []
    failed = []  # --may-fail
    failures = []
    burst = None
    if args.burst:
        first = messages["/scan"][0][1]
        for k in range(args.burst):
            cdr = bytearray(first)
            struct.pack_into("<i", cdr, 4, stamp_of(first)[0] + k)
            scan_w.write(raw(PointCloud2, bytes(cdr)))
            time.sleep(0.02)
        keys = ("scans_received", "scans_processed", "scans_failed", "queue_drops")

        def counts(s):
            c = {kv.key: kv.value for st in s.status for kv in st.values}
            return {k: int(c[k]) for k in keys} if all(k in c for k in keys) else None

        deadline = time.monotonic() + args.timeout
        while burst is None and time.monotonic() < deadline:
            inboxes["diagnostics"].poll()
            for _, s in inboxes["diagnostics"].items:
                c = counts(s)
                if c and c["scans_processed"] + c["scans_failed"] + c["queue_drops"] >= args.burst:
                    burst = c
                    break
            time.sleep(0.05)
        if burst is None:
            seen = [counts(s) for _, s in inboxes["diagnostics"].items[-3:]]
            raise SystemExit(f"FAIL: the node never accounted for {args.burst} scans within {args.timeout} s: {seen}")
        print(f"burst of {args.burst}: {burst}", flush=True)
    elif args.expect_failure:
        for log_time, cdr in messages["/scan"]:
            stamp = stamp_of(cdr)
            publish_tf_until(log_time)
            scan_w.write(raw(PointCloud2, cdr))
            accept = stamped_as(stamp)
            held, failed, seen = [], None, 0
            deadline = time.monotonic() + args.timeout
            while failed is None and time.monotonic() < deadline:
                inboxes["diagnostics"].poll()
                for _, s in inboxes["diagnostics"].items[seen:]:
                    if accept(s):
                        failed = {"level": s.status[0].level, "message": s.status[0].message}
                        break
                    if s.status[0].message not in [m for _, m in held]:
                        held.append((s.status[0].level, s.status[0].message))
                seen = len(inboxes["diagnostics"].items)
                time.sleep(0.02)
            if failed is None:
                raise SystemExit(f"FAIL: no status reporting scan {stamp} within {args.timeout} s: {held}")
            print(f"scan {stamp} failed: {failed['message']!r}", flush=True)
            failures.append({"stamp": list(stamp), "held": [{"level": l, "message": m} for l, m in held],
                             **failed})
    elif args.late_inputs:
        # Scans first: the node has neither the path nor a transform yet and must hold them.
        sent = []
        for log_time, cdr in messages["/scan"]:
            tick_clock()
            scan_w.write(raw(PointCloud2, cdr))
            sent.append((stamp_of(cdr), time.monotonic(), len(cdr)))
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            tick_clock()
            time.sleep(0.05)
        publish_tf_until(float("inf"))
        publish_inputs()
        print(f"late inputs: path and transforms published {len(sent)} scan(s) after the scans", flush=True)
        for stamp, at, size in sent:
            entry, latency = collect(stamp, at)
            print(f"scan {stamp}: {len(entry['filaments']['filaments'])} filaments, "
                  f"{latency * 1e3:.0f} ms after it was sent", flush=True)
            entry.update(stamp=list(stamp), latency_s=latency, write_s=0.0, points_bytes=size)
            results.append(entry)
    else:
        def send_bad(bad, what):
            """Sends a bad scan; returns the level and message of the status reporting it."""
            bad_stamp = stamp_of(bad)
            scan_w.write(raw(PointCloud2, bad))
            accept = stamped_as(bad_stamp)
            deadline = time.monotonic() + args.timeout
            while time.monotonic() < deadline:
                inboxes["diagnostics"].poll()
                hit = inboxes["diagnostics"].find(accept)
                if hit is not None:
                    print(f"{what} scan {bad_stamp}: {hit[1].status[0].message!r}", flush=True)
                    return {"level": hit[1].status[0].level, "message": hit[1].status[0].message}
                time.sleep(0.01)
            raise SystemExit(f"FAIL: no diagnostics about the {what} scan {bad_stamp} within {args.timeout} s")

        cut = renamed = None
        first = messages["/scan"][0][1]
        if args.cut_first:
            bad, size, keep = cut_cloud(first, stamp_of(first)[0] - 1)
            cut = dict(send_bad(bad, "cut"), data_bytes=keep, declared_bytes=size)
        if args.rename_field_first:
            old, new = args.rename_field_first.split(":")
            renamed = send_bad(renamed_field(first, old, new, stamp_of(first)[0] - 2), "renamed")
        for i, (log_time, cdr) in enumerate(messages["/scan"]):
            if args.empty_path_between and i == 1:
                # Replaces the latched path; the node must keep the plan it has.
                path_w.write(empty_path_msg())
                print("EMPTY PATH between the scans", flush=True)
                time.sleep(1.0)
            if args.restart and i == 1:
                # The new node's readers are new endpoints: wait until one shows up on /scan.
                old = set(scan_w.get_matched_subscriptions())
                print("RESTART", flush=True)
                end = time.monotonic() + args.timeout
                while not (set(scan_w.get_matched_subscriptions()) - old):
                    if time.monotonic() > end:
                        raise SystemExit(f"FAIL: no new node subscribed to /scan within {args.timeout} s")
                    time.sleep(0.02)
                print("a new node subscribed to /scan", flush=True)
                time.sleep(1.0)  # the latched path and transform reach the new node
            stamp = stamp_of(cdr)
            tick_clock()
            publish_tf_until(log_time)
            publish_paths_until(log_time)
            sent = time.monotonic()
            scan_w.write(raw(PointCloud2, cdr))
            written = time.monotonic()
            entry, latency = collect(stamp, sent)
            if "failed" in entry:
                print(f"scan {stamp} failed: {entry['failed']['message']!r}", flush=True)
                failed.append(entry["failed"])
                continue
            print(f"scan {stamp}: {len(entry['filaments']['filaments'])} filaments, publish-to-result "
                  f"{latency * 1e3:.0f} ms (write call {(written - sent) * 1e3:.0f} ms)", flush=True)
            entry.update(stamp=list(stamp), latency_s=latency, write_s=written - sent, points_bytes=len(cdr))
            results.append(entry)

    while time.monotonic() < started + args.linger:
        tick_clock()
        time.sleep(0.1)
    del extra

    doc = {"scans": results, "before_scan": to_plain(before[1])}
    if args.cut_first:
        doc["cut"] = cut
    if args.rename_field_first:
        doc["renamed"] = renamed
    if args.empty_path_first:
        doc["empty_path"] = empty_path
    if args.expect_failure:
        doc["failures"] = failures
    if args.may_fail:
        doc["failed"] = failed
    if args.burst:
        doc["burst"] = burst
    if "rosout" in inboxes:
        time.sleep(0.3)
        # take() returns at most 50 samples: drain until nothing is left.
        while True:
            before = len(inboxes["rosout"].items)
            inboxes["rosout"].poll()
            if len(inboxes["rosout"].items) == before:
                break
        doc["rosout"] = [to_plain(s) for _, s in inboxes["rosout"].items]
    with open(args.out, "w") as f:
        json.dump(doc, f)
    print(f"PEER OK: {len(results)} scan(s) answered", flush=True)


if __name__ == "__main__":
    try:
        main()
    except SystemExit as e:
        if e.code not in (None, 0):
            print(e.code, file=sys.stderr)
            sys.exit(1)
