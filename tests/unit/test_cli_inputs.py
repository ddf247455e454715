"""Bad input on the command line gets one line and exit 2, never a traceback: recordings to
replay, paths to record or write to, bus options, numbers out of range; and replay applies
the live path's acceptance rule."""
from __future__ import annotations

import errno
import json
import pathlib
import subprocess
import sys

import can
import pytest

from lander_rt import bus as canbus, cli
from lander_rt.protocol.codec import default_protocol

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
NODE = ["node", "--lander", str(CONFIGS / "lander.yaml"), "--gains", str(CONFIGS / "gains" / "case_a.yaml"),
        "--lockstep"]


def recording(path: pathlib.Path, n: int = 100) -> pathlib.Path:
    p = default_protocol()
    with can.Logger(str(path)) as log:
        for i in range(n):
            log.on_message_received(can.Message(timestamp=1.0 + i * 1e-3, arbitration_id=p["HipState"].frame_id,
                                                data=p["HipState"].encode((0.7, 0.0, 1.0), i % 15), is_extended_id=False))
    return path


def one_line_error(capsys, argv: list[str]) -> str:
    assert cli.main(argv) == cli.EXIT_CONFIG
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err + captured.out
    return captured.err


def written(path: pathlib.Path, data: bytes | None) -> pathlib.Path:
    if data is not None:
        path.write_bytes(data)
    return path


@pytest.mark.parametrize("name, data, message", [
    ("missing.log", None, "missing.log: no such file"),
    ("empty.log", b"", "empty.log: empty, no frames to replay"),
    ("bin.blf", bytes(range(256)) * 8, "bin.blf: not a readable .blf recording (BLFParseError"),
    ("folder.log", "folder", "is a folder, not a recording"),
    ("x.pcap", b"x", "cannot replay a .pcap file"),
])
def test_a_recording_that_cannot_be_replayed_is_named_in_one_line(tmp_path, capsys, name, data, message):
    if data == "folder":
        (tmp_path / name).mkdir()
        data = None
    err = one_line_error(capsys, [*NODE, "--replay", str(written(tmp_path / name, data))])
    assert message in err


@pytest.mark.parametrize("suffix, warning", [
    (".blf", "truncated: {n} of the 100 objects its header counts could be read"),
    (".log", "the last line is cut short"),
])
def test_a_truncated_recording_replays_what_it_holds_with_a_warning(tmp_path, capsys, suffix, warning):
    whole = recording(tmp_path / f"whole{suffix}").read_bytes()
    cut = len(whole) // 2 + (0 if suffix == ".blf" else 7)  # .log: mid-line
    (tmp_path / f"cut{suffix}").write_bytes(whole[:cut])
    stats = tmp_path / "stats.json"
    assert cli.main([*NODE, "--replay", str(tmp_path / f"cut{suffix}"), "--stats", str(stats)]) == 0
    out = capsys.readouterr().out
    n = len(list(can.LogReader(str(tmp_path / f"cut{suffix}")))) if suffix == ".blf" else 0  # python-can's count
    assert f"node: replay {tmp_path / f'cut{suffix}'}: {warning.format(n=n)}" in out
    assert json.loads(stats.read_text())["ended_by"] == "end_of_recording"  # not "stop" (issue 21)


def test_a_corrupt_text_recording_replays_up_to_the_damage_and_says_where(tmp_path, capsys):
    text = recording(tmp_path / "r.asc").read_text().splitlines(keepends=True)
    assert text[40].rstrip().endswith(" Rx   d 8 " + text[40].split(" d 8 ")[1].strip())
    text[40] = text[40].rstrip()[:-2] + "ZZ\n"  # a frame whose last data byte is no hex
    (tmp_path / "bad.asc").write_text("".join(text))
    assert cli.main([*NODE, "--replay", str(tmp_path / "bad.asc")]) == 0
    assert "unreadable after frame" in capsys.readouterr().out


def test_replay_rejects_an_extended_id_as_the_live_path_does(tmp_path):
    """0x00000200 as a 29-bit ID is no HipState: live and replayed, the same rejection."""
    p = default_protocol()
    hip = p["HipState"]
    log = tmp_path / "ext.log"
    log.write_text(f"(1.000000) vcan0 {hip.frame_id:08X}#{hip.encode((0.7, 0.0, 1.0), 0).hex().upper()}\n"
                   f"(1.001000) vcan0 {hip.frame_id:03X}#{hip.encode((0.7, 0.0, 1.0), 1).hex().upper()}\n")
    replay = canbus.ReplayFrameIO(str(log), realtime=False)
    replayed = [replay.recv(0), replay.recv(0)]
    with can.Bus(interface="virtual", channel="ext-id") as tx, can.Bus(interface="virtual", channel="ext-id") as rx:
        live = canbus.frame_io(rx)
        tx.send(can.Message(arbitration_id=hip.frame_id, data=hip.encode((0.7, 0.0, 1.0), 0), is_extended_id=True))
        tx.send(can.Message(arbitration_id=hip.frame_id, data=hip.encode((0.7, 0.0, 1.0), 1), is_extended_id=False))
        received = [live.recv(1.0), live.recv(1.0)]
    assert [f.frame_id for f in replayed] == [f.frame_id for f in received] == [canbus.REJECTED_ID, hip.frame_id]


@pytest.mark.parametrize("argv, message", [
    (["--record", "run.pcap"], "--record run.pcap: python-can cannot write a .pcap file"),
    (["--stats", "{tmp}"], "is a folder; give a file name"),
    (["--stats", "{tmp}/no/such/stats.json"], "does not exist"),
    (["--record", "/proc/nowhere/run.log"], "does not exist"),
])
def test_outputs_are_checked_before_the_run(tmp_path, capsys, argv, message):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    err = one_line_error(capsys, [*NODE, "--replay", str(recording(tmp_path / "r.log")), *argv])
    assert message in err


@pytest.mark.parametrize("argv, message", [
    (["bus-load", "--bitrate", "0"], "argument --bitrate: 0 is not at least 1"),
    (["bus-load", "--rate", "-5"], "argument --rate: -5 is not a finite number above 0"),
    (["bus-load", "--rate", "nan"], "argument --rate: nan is not a finite number above 0"),
    (["node", "--ticks", "0"], "argument --ticks: 0 is not at least 1"),
    (["node", "--bus-option", "port"], "argument --bus-option: 'port' is not KEY=VALUE"),
])
def test_numbers_out_of_range_are_refused_by_the_parser(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        cli.main(argv)
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_a_kernel_without_socketcan_is_said_with_what_to_use_instead(monkeypatch, capsys):
    def no_af_can(**kwargs):
        raise OSError(errno.EAFNOSUPPORT, "Address family not supported by protocol")

    monkeypatch.setattr(can, "Bus", no_af_can)
    err = one_line_error(capsys, ["node", "--interface", "socketcan", "--channel", "vcan0", "--no-rt"])
    assert "this kernel has no SocketCAN" in err and "--interface udp_multicast" in err and "--interface virtual" in err


def test_a_multicast_bus_that_cannot_open_is_one_line_naming_what_its_channel_is():
    # a real udp_multicast bus: it fails after python-can's BusABC.__init__, whose half-built
    # object used to add "UdpMulticastBus was not properly shut down" to the message
    proc = subprocess.run([str(pathlib.Path(sys.executable).parent / "lander-rt"), "node", "--interface",
                           "udp_multicast", "--channel", "vcan0", "--no-rt"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "--channel vcan0: cannot open" in proc.stderr and "multicast group, e.g. 239.74.163.2" in proc.stderr


def test_torque_json_is_valid_json_for_a_nonfinite_state(capsys):
    assert cli.main(["torque", "--lander", str(CONFIGS / "lander.yaml"), "--normal", "nan", "--json"]) == 0

    def refuse(constant):
        raise AssertionError(f"bare {constant} in the JSON")

    out = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert out["foot_force"]["normal_n"] is None and "NONFINITE_INPUT" in out["status"]


@pytest.mark.parametrize("target, message", [
    ("{tmp}", "-o {tmp}: is a folder; give a file name"),
    ("{tmp}/gains.yaml/x.h", "{tmp}/gains.yaml is a file, not a folder"),
    ("{tmp}/none/x.h", "folder {tmp}/none does not exist"),
    ("/proc/x.h", "cannot write in /proc"),
])
def test_export_gains_to_a_path_it_cannot_write_says_so_and_leaves_nothing(tmp_path, capsys, target, message):
    (tmp_path / "gains.yaml").write_text((CONFIGS / "gains" / "case_a.yaml").read_text())
    before = sorted(tmp_path.iterdir())
    err = one_line_error(capsys, ["export-gains", str(tmp_path / "gains.yaml"), "-o",
                                  target.replace("{tmp}", str(tmp_path))])
    assert message.replace("{tmp}", str(tmp_path)) in err
    assert sorted(tmp_path.iterdir()) == before
