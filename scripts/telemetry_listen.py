#!/usr/bin/python3
"""Receives teleaid's telemetry datagrams (README "Telemetry", schema v1), prints each as one
JSON line on stdout, and on exit (Ctrl-C, --count, --idle) reports on stderr: datagrams
received, loss (gaps in "seq"), duplicates and reordering, and the latency sent_ns - capture_ns
(the time from the camera's capture timestamp to the datagram leaving teleaid, both on
teleaid's CLOCK_MONOTONIC) as p50/p99/max in microseconds.

    scripts/telemetry_listen.py --port 5005                      # unicast, any local address
    scripts/telemetry_listen.py --port 5005 --group 239.255.0.1  # join a multicast group
    scripts/telemetry_listen.py --port 5005 --idle 2 --check-log L.jsonl  # and compare with a log

--check-log compares every datagram with the per-frame log line of its frame ("frame"): the
state, found, the pose and the error must be the very same numbers. Standard library only.
"""
import argparse
import json
import socket
import struct
import sys


def percentile(values, p):
    if not values:
        return float("nan")
    v = sorted(values)
    return v[min(len(v) - 1, int(p * (len(v) - 1) + 0.5))]


def open_socket(args):
    family = socket.AF_INET6 if ":" in (args.group or args.bind) else socket.AF_INET
    s = socket.socket(family, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    bind = args.bind
    if args.group:
        bind = "::" if family == socket.AF_INET6 else "0.0.0.0"
    s.bind((bind, args.port))
    if args.group:
        if family == socket.AF_INET:
            mreq = socket.inet_aton(args.group) + socket.inet_aton(args.interface_address)
            s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        else:
            index = socket.if_nametoindex(args.interface) if args.interface else 0
            mreq = socket.inet_pton(socket.AF_INET6, args.group) + struct.pack("@I", index)
            s.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_JOIN_GROUP, mreq)
    return s


def compare_with_log(datagrams, log_path):
    """Mismatches between each datagram and the log line of its frame, as strings."""
    log = {}
    with open(log_path, encoding="utf-8") as f:
        for line in f:
            if line.strip():
                entry = json.loads(line)
                log[entry["frame"]] = entry
    problems = []
    for d in datagrams:
        line = log.get(d["frame"])
        if line is None:
            problems.append("frame %d: not in the log" % d["frame"])
            continue
        for key in ("sequence", "state", "found"):
            if d.get(key) != line.get(key):
                problems.append("frame %d: %s %r, log %r" % (d["frame"], key, d.get(key), line.get(key)))
        if line.get("found"):
            rows = [x for row in line["T_camera_target"] for x in row]
            if d.get("T_camera_target") != rows:
                problems.append("frame %d: T_camera_target differs" % d["frame"])
        if "error" in line:
            err = dict(line["error"])
            within = err.pop("within_tolerance", None)
            if d.get("error") != err or d.get("within_tolerance") != within:
                problems.append("frame %d: error differs" % d["frame"])
        elif "error" in d:
            problems.append("frame %d: an error the log does not have" % d["frame"])
    missing = sorted(set(log) - {d["frame"] for d in datagrams})
    if missing:
        problems.append("%d logged frames without a datagram (first: %d)" % (len(missing), missing[0]))
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--bind", default="0.0.0.0", help="local address (default 0.0.0.0; '::' for IPv6)")
    ap.add_argument("--group", help="a multicast group to join (IPv4 or IPv6)")
    ap.add_argument("--interface-address", default="0.0.0.0", help="IPv4 multicast: the interface's address")
    ap.add_argument("--interface", help="IPv6 multicast: the interface's name")
    ap.add_argument("--count", type=int, default=0, help="stop after this many datagrams")
    ap.add_argument("--idle", type=float, default=0.0, help="stop after this many seconds without one (after the first)")
    ap.add_argument("--quiet", action="store_true", help="no JSON lines, the report only")
    ap.add_argument("--check-log", help="compare with this per-frame log (teleaid replay/run --log)")
    args = ap.parse_args()

    sock = open_socket(args)
    received, bad = [], 0
    try:
        while not args.count or len(received) < args.count:
            sock.settimeout(args.idle if (args.idle and received) else None)
            try:
                data, _ = sock.recvfrom(65536)
            except socket.timeout:
                break
            try:
                d = json.loads(data.decode("utf-8"))
                if d.get("v") != 1:
                    raise ValueError("schema version %r" % d.get("v"))
            except ValueError as e:
                bad += 1
                print("telemetry_listen: not a v1 datagram (%s): %r" % (e, data[:80]), file=sys.stderr)
                continue
            received.append(d)
            if not args.quiet:
                sys.stdout.write(json.dumps(d, separators=(",", ":")) + "\n")
                sys.stdout.flush()
    except KeyboardInterrupt:
        pass

    seqs = [d["seq"] for d in received]
    lost = duplicates = reordered = 0
    if seqs:
        unique = set(seqs)
        duplicates = len(seqs) - len(unique)
        lost = max(seqs) - min(seqs) + 1 - len(unique)
        reordered = sum(1 for a, b in zip(seqs, seqs[1:]) if b < a)
    latency_us = [(d["sent_ns"] - d["capture_ns"]) * 1e-3 for d in received if d.get("capture_ns", 0) > 0]
    report = {
        "received": len(received),
        "not_v1": bad,
        "lost": lost,
        "duplicates": duplicates,
        "reordered": reordered,
        "first_seq": min(seqs) if seqs else None,
        "last_seq": max(seqs) if seqs else None,
        "capture_to_sent_us": {
            "p50": round(percentile(latency_us, 0.50), 1),
            "p99": round(percentile(latency_us, 0.99), 1),
            "max": round(max(latency_us), 1) if latency_us else None,
        },
        "found": sum(1 for d in received if d.get("found")),
    }
    status = 0
    if args.check_log:
        problems = compare_with_log(received, args.check_log)
        report["log_mismatches"] = len(problems)
        for p in problems[:20]:
            print("telemetry_listen: " + p, file=sys.stderr)
        status = 1 if problems else 0
    print("telemetry_listen: " + json.dumps(report), file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
