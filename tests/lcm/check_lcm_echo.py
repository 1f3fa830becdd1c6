#!/usr/bin/env python3
"""gpmpc-lcm-echo against what was written, field by field.

  check_lcm_echo.py log ECHO FIXTURE
      writes the fixture's logs (lcm_echo_fixture) and runs the echo on them
      in text, JSON and CSV modes, with and without --key-file;
  check_lcm_echo.py live OUTPUT COUNT
      checks the JSON lines a live echo (--count COUNT) printed while
      lcm_log_probe published the samples (lcm_echo_live.sh).

The expected values are those of sample_messages.hpp, computed here again
from the same expressions (so the C++ and this oracle agree only if the
echo printed every value exactly).
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

FAILURES = []


def check(condition, what):
    if not condition:
        FAILURES.append(what)
        print("FAIL " + what)


def same(actual, expected, what):
    ok = actual == expected or (isinstance(expected, float) and math.isnan(expected) and
                                isinstance(actual, float) and math.isnan(actual))
    check(ok, "%s: %r, expected %r" % (what, actual, expected))


def sample_state(seq=41):
    n = 4
    return {
        "utime": 1700000000123456, "seq": seq, "num_joints": n,
        "q": [0.1 * (j + 1) - 0.25 if j < n else 0.0 for j in range(8)],
        "qd": [-0.5 * (j + 1) if j < n else 0.0 for j in range(8)],
        "tau_measured": [3.0 + j if j < n else 0.0 for j in range(8)],
        "flags": 2 | 4, "session_id": 0x123456789abc, "lease_session_id": 0x23456789abcd,
        "mac": "00" * 32,
    }


def sample_command():
    n = 4
    return {
        "utime": 1700000000125000, "seq": 40, "state_seq": 41, "state_utime": 1700000000123456,
        "num_joints": n, "tau": [-12.5 + 2.0 * j if j < n else 0.0 for j in range(8)],
        "mode": 2, "flags": 4, "session_id": 0x23456789abcd, "state_session_id": 0x123456789abc,
    }


def sample_status():
    n = 3
    return {
        "utime": 1700000000126000, "seq": 39, "state_seq": 41, "state_utime": 1700000000123456,
        "mode": 4, "qp_status": 1, "qp_iterations": 17, "active_set_size": 5, "flags": 2 | 16,
        "step_count": 123456, "step_time_us": 812.5, "compute_window_steps": 1000,
        "step_time_p50_us": 640.25, "step_time_p99_us": 1210.75, "step_time_max_us": 2933.0,
        "deadline_misses": 3,
        "rejected": [(0 if i == 7 else 100 + i) if i < 8 else 0 for i in range(12)],
        "num_tracked": n,
        "tracking_error": [0.001 * (i + 1) if i < n else 0.0 for i in range(8)],
        "gp_mean": [0.4 - 0.1 * i if i < n else 0.0 for i in range(8)],
        "gp_std": [0.02 * (i + 1) if i < n else 0.0 for i in range(8)],
        "skill_time_s": 2.75, "session_id": 0x23456789abcd, "active_skill": "reach-left",
        "skill_progress": 0.6875, "loaded_skills": 2, "request_id": 1700000000120000,
        "request_result": 3, "requests_refused": 4, "skill_switches": 6,
        "adaptive": [1000 + 10 * i if i < 6 else 0 for i in range(8)],
    }


def sample_skill_command():
    return {
        "utime": 1700000000119000, "seq": 5, "request_id": 1700000000120000, "action": 1,
        "skill": "reach-right", "path": "/var/lib/gpmpc/skills/reach-right.gpskill", "mac": "00" * 32,
    }


SAMPLES = {"arm_state_t": sample_state(), "arm_command_t": sample_command(),
           "controller_status_t": sample_status(), "skill_command_t": sample_skill_command()}
CHANNELS = {"arm_state_t": "ARM_STATE", "arm_command_t": "ARM_COMMAND",
            "controller_status_t": "CONTROLLER_STATUS", "skill_command_t": "SKILL_COMMAND"}


def json_value(value):
    """A JSON entry as a Python value: the echo writes non-finite reals as strings."""
    if value in ("nan", "inf", "-inf"):
        return float(value)
    return value


def check_json_fields(record, expected, what):
    for name, value in expected.items():
        check(name in record, "%s: no field %s" % (what, name))
        if name not in record:
            continue
        actual = record[name]
        if isinstance(value, list):
            check(isinstance(actual, list) and len(actual) == len(value),
                  "%s: %s has %r entries, expected %d" % (what, name, actual, len(value)))
            for i, (a, e) in enumerate(zip(actual, value)):
                same(json_value(a), e, "%s %s[%d]" % (what, name, i))
        else:
            same(json_value(actual), value, "%s %s" % (what, name))


def text_value(text):
    if text.startswith('"'):
        return text[1:-1]
    if text.startswith("["):
        return [text_value(t) for t in text[1:-1].split(",")] if text != "[]" else []
    if text.startswith("<"):
        return text
    try:
        return int(text)
    except ValueError:
        return float(text)


def parse_text_line(line):
    """'CHANNEL type a=1 b=[1,2] s="x"' -> (channel, type, {a: 1, ...}); the
    samples' strings hold no spaces."""
    words = line.split(" ")
    fields = {}
    for word in words[2:]:
        name, _, value = word.partition("=")
        fields[name] = text_value(value)
    return words[0], words[1], fields


def trimmed(expected, count_fields):
    """The text form's arrays: only the live entries."""
    out = dict(expected)
    for name, value in expected.items():
        if isinstance(value, list) and name in count_fields:
            out[name] = value[:expected[count_fields[name]]]
        if name == "mac":
            del out[name]
    return out


COUNT_FIELDS = {"q": "num_joints", "qd": "num_joints", "tau_measured": "num_joints", "tau": "num_joints",
                "tracking_error": "num_tracked", "gp_mean": "num_tracked", "gp_std": "num_tracked"}


def run(args, expect_status=0):
    result = subprocess.run(args, capture_output=True, text=True, timeout=60)
    check(result.returncode == expect_status, "%s exited %d, expected %d; stderr: %s" %
          (" ".join(args), result.returncode, expect_status, result.stderr.strip()))
    return result


def second_state():
    state = sample_state(seq=42)
    state["qd"][1] = float("nan")
    state["tau_measured"][0] = float("-inf")
    return state


def check_log_modes(echo, fixture, work):
    log = os.path.join(work, "main.lcmlog")
    key = os.path.join(work, "bus.key")
    run([fixture, "log", log, key])

    # Text: one line per event, in order.
    lines = run([echo, "--log", log]).stdout.splitlines()
    check(len(lines) == 9, "text: %d lines, expected 9: %r" % (len(lines), lines))
    if len(lines) == 9:
        for index, type_name in ((0, "arm_state_t"), (1, "arm_command_t"), (2, "controller_status_t"),
                                 (3, "skill_command_t")):
            channel, shown_type, fields = parse_text_line(lines[index])
            same(channel, CHANNELS[type_name], "text line %d channel" % index)
            same(shown_type, type_name, "text line %d type" % index)
            for name, value in trimmed(SAMPLES[type_name], COUNT_FIELDS).items():
                same(fields.get(name), value, "text %s %s" % (type_name, name))
        same(parse_text_line(lines[0])[2]["mac"], "<zero>", "text arm_state_t mac")
        same(parse_text_line(lines[1])[2]["mac"], "<set>", "text arm_command_t mac")
        same(parse_text_line(lines[2])[2]["mac"], "<set>", "text controller_status_t mac")
        same(lines[4], "OTHER_TOOL: 12 bytes, not a gpmpc type (fingerprint 0x0102030405060708)", "text unknown")
        check(lines[5].startswith("CONTROLLER_STATUS controller_status_t: ") and "do not decode" in lines[5],
              "text truncated status: %r" % lines[5])
        check(lines[6].startswith("SKILL_COMMAND skill_command_t: ") and "do not decode" in lines[6],
              "text skill command with a zero string length: %r" % lines[6])
        fields = parse_text_line(lines[7])[2]
        check(lines[7].split(" ")[2:4] == ["utime=1700000000123456", "seq=42"], "text second state: %r" % lines[7])
        check("qd=[-0.5,nan,-1.5,-2]" in lines[7] and "tau_measured=[-inf,4,5,6]" in lines[7],
              "text non-finite values: %r" % lines[7])
        same(lines[8], "SHORT: 3 bytes, not a gpmpc type (shorter than a fingerprint)", "text short payload")

    # --only-known, --channel and --count.
    lines = run([echo, "--log", log, "--only-known"]).stdout.splitlines()
    check(len(lines) == 7 and not any("not a gpmpc type" in l for l in lines), "--only-known: %r" % lines)
    lines = run([echo, "--log", log, "--channel", "ARM_.*"]).stdout.splitlines()
    same([l.split(" ")[0] for l in lines], ["ARM_STATE", "ARM_COMMAND", "ARM_STATE"], "--channel ARM_.*")
    lines = run([echo, "--log", log, "--channel", "ARM"]).stdout.splitlines()
    same(lines, [], "--channel matches whole names only")
    lines = run([echo, "--log", log, "--count", "2"]).stdout.splitlines()
    same(len(lines), 2, "--count 2")
    lines = run([echo, "--log", log, "--duration", "0.0025"]).stdout.splitlines()
    same([l.split(" ")[0] for l in lines], ["ARM_STATE", "ARM_COMMAND", "CONTROLLER_STATUS"],
         "--duration 0.0025: the events of the log's first 2.5 ms")

    # JSON: every field, every entry, plus channel, type, receive time.
    lines = run([echo, "--log", log, "--json"]).stdout.splitlines()
    records = [json.loads(l) for l in lines]
    same(len(records), 9, "json records")
    if len(records) == 9:
        for index, type_name in ((0, "arm_state_t"), (1, "arm_command_t"), (2, "controller_status_t"),
                                 (3, "skill_command_t")):
            record = records[index]
            same(record["channel"], CHANNELS[type_name], "json %d channel" % index)
            same(record["type"], type_name, "json %d type" % index)
            same(record["receive_utime"], 1000000 + 1000 * index, "json %d receive_utime" % index)
            same(record["event"], index, "json %d event" % index)
            check_json_fields(record, SAMPLES[type_name], "json " + type_name)
        same(records[2]["mac"], "".join("%02x" % (i + 1) for i in range(32)), "json status mac")
        check(records[1]["mac"] != "00" * 32, "json command mac is set")
        same(records[4]["type"], None, "json unknown type")
        same(records[4]["size"], 12, "json unknown size")
        check("not a gpmpc type" in records[4]["error"], "json unknown error: %r" % records[4])
        same(records[5]["type"], "controller_status_t", "json truncated type")
        check("do not decode" in records[5]["error"], "json truncated error: %r" % records[5])
        check("do not decode" in records[6].get("error", ""), "json zero-length string: %r" % records[6])
        check_json_fields(records[7], second_state(), "json second state")
        check("mac_verified" not in records[0], "json: no mac_verified without a key")

    # --key-file: the signed command verifies, the others do not.
    lines = run([echo, "--log", log, "--json", "--only-known", "--key-file", key]).stdout.splitlines()
    verified = [json.loads(l).get("mac_verified") for l in lines]
    same(verified, [False, True, False, False, None, None, False], "json mac_verified per message")
    lines = run([echo, "--log", log, "--key-file", key, "--count", "2"]).stdout.splitlines()
    check(len(lines) == 2 and lines[0].endswith(" mac_verified=no") and lines[1].endswith(" mac_verified=yes"),
          "text mac_verified: %r" % lines)

    # CSV of ARM_STATE: a header of flattened names, one row per message.
    out = os.path.join(work, "state.csv")
    run([echo, "--log", log, "--csv", "--channel", "ARM_STATE", "--out", out])
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    header = (["event", "receive_utime", "utime", "seq", "num_joints"] +
              ["%s_%d" % (name, i) for name in ("q", "qd", "tau_measured") for i in range(4)] +
              ["flags", "session_id", "lease_session_id", "mac"])
    same(rows[0] if rows else None, header, "csv header")
    same(len(rows), 3, "csv rows (header and two states)")
    for row, event, state in zip(rows[1:], (0, 7), (sample_state(), second_state())):
        cells = dict(zip(rows[0], row))
        same(int(cells["event"]), event, "csv event")
        same(int(cells["receive_utime"]), 1000000 + 1000 * event, "csv receive_utime")
        for name, value in state.items():
            if isinstance(value, list):
                for i in range(4):
                    same(float(cells["%s_%d" % (name, i)]), value[i], "csv event %d %s_%d" % (event, name, i))
            elif name == "mac":
                same(cells[name], value, "csv mac")
            else:
                same(int(cells[name]), value, "csv event %d %s" % (event, name))

    # CSV of SKILL_COMMAND: strings kept; event 6 does not decode: an error naming it.
    out = os.path.join(work, "skill.csv")
    result = run([echo, "--log", log, "--csv", "--channel", "SKILL_COMMAND", "--out", out], expect_status=1)
    check("event 6 on SKILL_COMMAND" in result.stderr, "csv names the undecodable event: %r" % result.stderr)
    check(not os.path.exists(out) and not os.path.exists(out + ".partial"), "csv: no file left after an error")
    result = run([echo, "--log", log, "--csv", "--channel", "SKILL_COMMAND", "--count", "1", "--out", out])
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    same(len(rows), 1, "csv skill rows")
    if rows:
        for name, value in sample_skill_command().items():
            same(rows[0][name] if isinstance(value, str) else int(rows[0][name]), value, "csv skill " + name)
    # A channel without gpmpc messages, and one with an unknown payload.
    result = run([echo, "--log", log, "--csv", "--channel", "OTHER_TOOL", "--out", out], expect_status=1)
    check("event 4 on OTHER_TOOL" in result.stderr and "not a gpmpc type" in result.stderr,
          "csv unknown payload: %r" % result.stderr)
    result = run([echo, "--log", log, "--csv", "--channel", "NOBODY", "--out", out], expect_status=1)
    check("no message on channel NOBODY" in result.stderr, "csv empty channel: %r" % result.stderr)

    # Another type on the channel, and more entries than the header has.
    mixed = os.path.join(work, "mixed.lcmlog")
    run([fixture, "mixed", mixed])
    result = run([echo, "--log", mixed, "--csv", "--channel", "ARM_STATE", "--out", out], expect_status=1)
    check("event 2 on ARM_STATE" in result.stderr and "arm_command_t" in result.stderr,
          "csv mixed types: %r" % result.stderr)
    growing = os.path.join(work, "growing.lcmlog")
    run([fixture, "growing", growing])
    result = run([echo, "--log", growing, "--csv", "--channel", "ARM_STATE", "--out", out], expect_status=1)
    check("event 1 on ARM_STATE" in result.stderr and "num_joints is 4" in result.stderr,
          "csv growing joint count: %r" % result.stderr)


def check_live(output, count):
    with open(output) as f:
        lines = f.read().splitlines()
    same(len(lines), count, "live: lines printed with --count %d" % count)
    types_seen = set()
    for line in lines:
        record = json.loads(line)
        type_name = record.get("type")
        check(type_name in SAMPLES, "live: unexpected line %r" % line)
        if type_name not in SAMPLES:
            continue
        types_seen.add(type_name)
        same(record["channel"], CHANNELS[type_name], "live channel of " + type_name)
        check(record["receive_utime"] > 0, "live receive_utime")
        check_json_fields(record, SAMPLES[type_name], "live " + type_name)
    same(sorted(types_seen), sorted(SAMPLES), "live: every type seen")


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "log":
        with tempfile.TemporaryDirectory() as work:
            check_log_modes(sys.argv[2], sys.argv[3], work)
    elif len(sys.argv) == 4 and sys.argv[1] == "live":
        check_live(sys.argv[2], int(sys.argv[3]))
    else:
        print(__doc__)
        return 2
    print("%d failures" % len(FAILURES))
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
