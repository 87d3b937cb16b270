"""Campaign files that a kill, a crafted file or a bad setting can leave: no code runs from data, a
cut log line is dropped before a resume, and a campaign that never succeeds says so (exit 1)."""

from __future__ import annotations

import json
import os
import pickle

import pytest

from leg_testbench.cli import main

BASE = ["optimize", "int2bot-squat", "--optimizer", "pso", "--population", "3", "--generations", "3",
        "--duration", "0.3", "--set", "fc_switch_time=0.1", "--quiet"]


class _Exploit:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "c"
    assert main(BASE + ["--out", str(out)]) == 0
    return json.loads((out / "best.json").read_text()), (out / "evaluations.jsonl").read_text().splitlines()


def _killed_after(out, n_lines: int, whole_lines: list[str], cut: str = "") -> None:
    """A campaign directory as a kill after n evaluations leaves it (history of the complete generations)."""
    assert main(BASE + ["--out", str(out)]) == 0
    history = (out / "history.jsonl").read_text().splitlines()
    generations = {json.loads(line)["generation"] for line in whole_lines[:n_lines]}
    complete = [h for h in history if json.loads(h)["generation"] < max(generations)]
    (out / "history.jsonl").write_text("".join(h + "\n" for h in complete))
    (out / "evaluations.jsonl").write_text("".join(line + "\n" for line in whole_lines[:n_lines]) + cut)
    (out / "checkpoint.json").write_text(json.dumps({"generations": len(complete)}) + "\n")


def test_a_crafted_pickle_runs_nothing_and_the_resume_ends_where_the_whole_campaign_ends(whole, tmp_path):
    best, lines = whole
    out = tmp_path / "c"
    _killed_after(out, 4, lines)
    marker = tmp_path / "pwned"
    (out / "checkpoint.pkl").write_bytes(pickle.dumps(_Exploit(marker)))
    assert main(["optimize", "--resume", str(out), "--quiet"]) == 0
    assert not marker.exists()
    assert json.loads((out / "best.json").read_text()) == best


def test_a_cut_last_line_is_dropped_before_the_resume_appends(whole, tmp_path, capsys):
    best, lines = whole
    out = tmp_path / "c"
    _killed_after(out, 5, lines, cut=lines[5][: len(lines[5]) // 2])
    assert main(["optimize", "--resume", str(out), "--quiet"]) == 0
    assert "dropped" in capsys.readouterr().err
    records = [json.loads(line) for line in (out / "evaluations.jsonl").read_text().splitlines()]
    # every line parses, the 5 finished evaluations were not run again, and the result is the whole one's
    assert len(records) == len(lines)
    assert [r["params"] for r in records[:5]] == [json.loads(line)["params"] for line in lines[:5]]
    assert json.loads((out / "best.json").read_text()) == best


@pytest.mark.parametrize("name, text", [("checkpoint.json", "{not json"), ("campaign.json", '{"experiment": 3}'),
                                        ("campaign.json", "\x00\x01binary")])
def test_a_corrupt_campaign_file_is_bad_input_naming_it(name, text, whole, tmp_path, capsys):
    out = tmp_path / "c"
    _killed_after(out, 4, whole[1])
    (out / name).write_text(text)
    assert main(["optimize", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and name in err


def test_a_campaign_in_which_every_evaluation_fails_exits_1_and_says_why(tmp_path, capsys):
    out = tmp_path / "c"
    code = main(BASE[:-1] + ["--generations", "1", "--population", "2", "--set", "scene=nosuch.xml", "--out", str(out),
                             "--quiet"])
    assert code == 1
    err = capsys.readouterr().err
    assert "no evaluation of the campaign succeeded" in err and "2 error" in err and "nosuch.xml" in err


@pytest.mark.parametrize("args, needle", [(["--set", "frequency_hz=50"], "out of range"),
                                          (["--duration", "inf"], "finite number of seconds")])
def test_fixed_settings_are_checked_before_the_first_evaluation(args, needle, tmp_path, capsys):
    out = tmp_path / "c"
    assert main(BASE + args + ["--out", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert not (out / "evaluations.jsonl").exists()
