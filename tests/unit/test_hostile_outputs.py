"""What a hostile user can give the flight side's commands (issue 21): outputs that are devices,
FIFOs, links or the command's own input; a closed standard output; options a bus does not take;
SIGTERM where Python swallows it. Each refused in one line, nothing replaced, no traceback."""
from __future__ import annotations

import os
import pathlib
import signal
import stat
import subprocess
import sys

import pytest

from lander_rt import cli
from lander_rt.termination import Terminated, Termination, check

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
GAINS = CONFIGS / "gains" / "case_a.yaml"


def one_line(capsys, argv) -> str:
    assert cli.main(argv) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def specials(tmp_path: pathlib.Path) -> dict[str, pathlib.Path]:
    """A FIFO always; as root (CI) also a character device like /dev/null and /dev/full."""
    out = {"fifo": tmp_path / "fifo"}
    os.mkfifo(out["fifo"])
    if os.geteuid() == 0:
        for name, minor in (("null", 3), ("full", 7)):
            out[name] = tmp_path / name
            os.mknod(out[name], 0o666 | stat.S_IFCHR, os.makedev(1, minor))
    return out


@pytest.mark.parametrize("argv", [["export-gains", str(GAINS), "-o"],
                                  ["export-schedule", str(CONFIGS / "schedules" / "case_a_bands.yaml"), "-o"],
                                  ["node", "--interface", "virtual", "--channel", "x", "--ticks", "3", "--no-rt",
                                   "--stats"]])
def test_an_output_that_is_a_device_or_a_fifo_is_refused_and_left_as_it_was(tmp_path, capsys, argv):
    for kind, path in specials(tmp_path).items():
        before = os.stat(path).st_mode
        err = one_line(capsys, [*argv, str(path)])
        assert ("a FIFO" if kind == "fifo" else "a character device") in err
        assert os.stat(path).st_mode == before  # still the device or FIFO, never a regular file


def test_an_output_that_is_a_symbolic_link_is_refused_and_neither_link_nor_target_changes(tmp_path, capsys):
    target = tmp_path / "target.h"
    target.write_text("hello\n")
    link = tmp_path / "link.h"
    link.symlink_to(target)
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    for path in (link, loop):
        assert "symbolic link" in one_line(capsys, ["export-gains", str(GAINS), "-o", str(path)])
    assert link.is_symlink() and loop.is_symlink() and target.read_text() == "hello\n"


def test_an_output_that_is_the_commands_input_is_refused(tmp_path, capsys):
    gains = tmp_path / "g.yaml"
    gains.write_text(GAINS.read_text())
    assert "is also the input" in one_line(capsys, ["export-gains", str(gains), "-o", str(gains)])
    assert gains.read_text() == GAINS.read_text()
    err = one_line(capsys, ["node", "--interface", "virtual", "--channel", "x", "--ticks", "3", "--no-rt",
                            "--gains", str(gains), "--stats", str(gains)])
    assert "is also the input --gains" in err and gains.read_text() == GAINS.read_text()


def test_a_long_name_that_fits_the_file_system_is_written(tmp_path, capsys):
    out = tmp_path / ("h" * 250)
    assert cli.main(["export-gains", str(GAINS), "-o", str(out)]) == 0
    assert out.read_text().startswith("/*") and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    capsys.readouterr()
    assert "at most 255" in one_line(capsys, ["export-gains", str(GAINS), "-o", str(tmp_path / ("h" * 256))])


def test_a_header_from_a_path_that_is_not_utf8_is_written(tmp_path):
    odd = pathlib.Path(os.fsdecode(bytes(tmp_path) + b"/g\xff.yaml"))
    odd.write_text(GAINS.read_text())
    out = pathlib.Path(os.fsdecode(bytes(tmp_path) + b"/out\xff.h"))
    assert cli.main(["export-gains", str(odd), "-o", str(out)]) == 0
    assert "g\\xff.yaml" in out.read_text()


@pytest.mark.parametrize("argv", [["export-gains", str(GAINS)], ["schema", "gains"], ["check", "gains", str(GAINS)]])
def test_a_closed_standard_output_is_said_not_lost(argv):
    proc = subprocess.run([sys.executable, "-c", "import sys; from lander_rt.cli import main; sys.exit(main())",
                           *argv], stdout=None, stderr=subprocess.PIPE, text=True, preexec_fn=lambda: os.close(1))
    assert proc.returncode == cli.EXIT_CONFIG and "standard output is closed" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("argv, said", [
    (["node", "--bitrate", "500000", "--ticks", "1"], "--bitrate 500000: bus 0 load"),
    (["node", "--bitrate", "1", "--ticks", "1"], "--bitrate 1: bus 0 load"),
    (["node", "--interface", "udp_multicast", "--channel", "239.74.163.2", "--bus-option", "port=abc", "--ticks",
      "1", "--no-rt"], "Port config must be a number"),
    (["node", "--interface", "udp_multicast", "--channel", "239.74.163.2", "--bus-option", "port=99999999",
      "--ticks", "1", "--no-rt"], "inside 0-65535"),
    (["node", "--interface", "udp_multicast", "--channel", "239.74.163.2", "--bus-option", "nosuch=1", "--ticks",
      "1", "--no-rt"], "takes no such option"),
    (["bus-load", "--bitrate", "100000"], "refused: bus 0 load"),
    # the second hostile trial: a value python-can's socket code refuses, an option lander_rt sets itself
    (["node", "--interface", "udp_multicast", "--channel", "239.74.163.2", "--bus-option", "hop_limit=-7",
      "--ticks", "1", "--no-rt"], "--bus-option hop_limit=-7: python-can refused it"),
    (["node", "--interface", "udp_multicast", "--channel", "239.74.163.2", "--bus-option",
      "receive_own_messages=True", "--ticks", "1", "--no-rt"], "set by lander_rt itself"),
])
def test_a_bit_rate_or_a_bus_option_that_cannot_work_is_one_line(capsys, argv, said):
    assert said in one_line(capsys, argv)  # exit 2: 4 is a silent peer's, not a refusal


def test_stats_and_recording_into_one_file_is_refused_before_anything_is_written(tmp_path, capsys):
    both = tmp_path / "both.csv"
    said = one_line(capsys, ["node", "--ticks", "5", "--record", str(both), "--stats", str(both), "--no-rt"])
    assert "is also the --record file" in said and not both.exists()


def test_replaying_a_folder_says_it_is_a_folder(tmp_path, capsys):
    (tmp_path / "rec").mkdir()
    assert "is a folder, not a recording" in one_line(capsys, ["node", "--replay", str(tmp_path / "rec"), "--no-rt"])


class _SignalInDel:
    """An object whose finalizer receives SIGTERM: Python runs the handler there and swallows what it
    raises ("Exception ignored in ..."), as it did in a garbage collector's callback (issue 21)."""

    def __del__(self):
        signal.raise_signal(signal.SIGTERM)


def test_a_sigterm_python_swallows_still_stops_the_command_and_exits_143(monkeypatch, capsys):
    with Termination() as t:
        _SignalInDel()  # the handler ran inside __del__: its Terminated swallowed
        assert t.caught
        with pytest.raises(Terminated):
            check()  # a long loop's next step raises it

    def swallowed(args):  # a command that finishes although SIGTERM came (its raise swallowed)
        _SignalInDel()
        return 0

    monkeypatch.setattr(cli, "cmd_schema", swallowed)
    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with_func(parser(), swallowed))
    assert cli.main(["schema", "gains"]) == cli.EXIT_TERMINATED
    assert "terminated" in capsys.readouterr().err


def _with_func(parser, func):
    for action in parser._subparsers._group_actions:
        action.choices["schema"].set_defaults(func=func)
    return parser


def test_help_that_cannot_be_written_is_an_error_not_exit_0():
    if not os.path.exists("/dev/full"):
        pytest.fail("this test needs /dev/full (Linux)")
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-P", "-c",  # -P: the installed package, not the working folder's
                               "import sys; from lander_rt.cli import main; sys.exit(main())", "torque", "--help"],
                              stdout=full, stderr=subprocess.PIPE, text=True)
    assert proc.returncode == cli.EXIT_CONFIG and "the help could not be written" in proc.stderr


@pytest.mark.parametrize("argv, said", [
    (["export-gains", str(GAINS), "-o", ""], "empty: give a path"),
    (["export-gains", str(GAINS), "-o", "-"], "'-': give a file name"),
    (["node", "--stats", "", "--ticks", "1"], "empty: give a path"),
])
def test_an_empty_or_dash_output_path_is_refused(capsys, argv, said):
    with pytest.raises(SystemExit) as done:
        cli.main(argv)
    assert done.value.code == cli.EXIT_CONFIG and said in capsys.readouterr().err


def test_a_key_with_a_look_alike_character_is_shown_escaped_and_an_empty_file_says_so(tmp_path, capsys):
    text = GAINS.read_text().replace("k_fx_npm", "k_f\u0445_npm")  # Cyrillic kha for the x
    path = tmp_path / "g.yaml"
    path.write_text(text, encoding="utf-8")
    assert "k_f\\u0445_npm (escaped: not plain ASCII)" in one_line(capsys, ["check", "gains", str(path)])
    path.write_text("# only a comment\n")
    assert "the file is empty" in one_line(capsys, ["check", "gains", str(path)])


@pytest.mark.parametrize("mark, text", [
    ("plant.json", '{"plant": {"ended_by": "end"}, "summary": null}'),
    ("summary.json", '{"verdict": "soft"}'),
    ("landings.csv", "index,verdict\n0,soft\n"),
])
@pytest.mark.parametrize("option", ["--stats", "--record"])
def test_a_node_output_never_replaces_a_file_of_another_runs_folder(tmp_path, capsys, mark, text, option):
    """Issue 21's third hostile round (#21-#23): `node --stats RUN/plant.json` and `--record RUN/series.csv`
    replaced a plant run's files. A file of a folder a run or a study wrote is refused; a new file
    beside them, and a folder whose file only looks like a run's, are written as before."""
    run = tmp_path / "run"
    run.mkdir()
    (run / mark).write_text(text)
    (run / "series.csv").write_text("t_s\n0.0\n")
    victim = run / ("series.csv" if option == "--record" else mark)
    before = victim.read_bytes()
    name = victim.name if option == "--stats" else "series.log"
    argv = ["node", "--interface", "virtual", "--ticks", "1", option, str(victim if option == "--stats" else run / name)]
    if option == "--record":
        (run / name).write_text("a recording\n")
        victim, before = run / name, (run / name).read_bytes()
    assert cli.main(argv) == cli.EXIT_CONFIG
    assert "would replace a file of the run" in capsys.readouterr().err and victim.read_bytes() == before


def test_a_folder_is_a_runs_only_by_its_content(tmp_path):
    from lander_rt.outputs import run_mark

    (tmp_path / "plant.json").write_text('{"ended_by": "end"}')      # not the plant's layout
    (tmp_path / "summary.json").write_text('["verdict"]')            # not an object
    (tmp_path / "landings.csv").write_text("a,b\n1,2\n")            # not a table of landings
    assert run_mark(tmp_path) is None
    (tmp_path / "plant.json").write_text('{"plant": {"ended_by": "peer_limit"}, "summary": null}')
    assert run_mark(tmp_path) == "plant.json"
