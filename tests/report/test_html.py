"""The HTML report: a well-formed, self-contained page with the results table, every figure, each case's summary
and the notes, all text escaped, written atomically."""

from __future__ import annotations

import copy
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest

from ecodrive.cases import get_case
from ecodrive.report.html import REPORT_FILE_NAME, parse_pipe_table, write_report
from ecodrive.scenario import load_scenario
from ecodrive.sim.runner import run_case

VOID_TAGS = {"meta", "img", "br", "hr", "link", "input", "source", "wbr"}
MALICIOUS = "<script>alert('x')</script> & <img src=x onerror=alert(1)> \"quoted\""


class Page(HTMLParser):
    """A strict reader: every element closes in order; collects tables, images, captions and list items."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.start_tags: list[tuple[str, dict[str, str | None]]] = []
        self.tables: list[list[list[str]]] = []
        self.cell_classes: list[list[list[str]]] = []
        self.captions: list[str] = []
        self.items: list[str] = []
        self.text: list[str] = []
        self._cell: list[str] | None = None
        self._caption: list[str] | None = None
        self._item: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.start_tags.append((tag, dict(attrs)))
        if tag not in VOID_TAGS:
            self.stack.append(tag)
        if tag == "table":
            self.tables.append([])
            self.cell_classes.append([])
        elif tag == "tr":
            self.tables[-1].append([])
            self.cell_classes[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
            self.cell_classes[-1][-1].append(dict(attrs).get("class") or "")
        elif tag == "figcaption":
            self._caption = []
        elif tag == "li":
            self._item = []

    def handle_endtag(self, tag: str) -> None:
        assert self.stack and self.stack[-1] == tag, (
            f"</{tag}> closes <{self.stack[-1] if self.stack else None}>"
        )
        self.stack.pop()
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "figcaption" and self._caption is not None:
            self.captions.append("".join(self._caption))
            self._caption = None
        elif tag == "li" and self._item is not None:
            self.items.append("".join(self._item))
            self._item = None

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        for buf in (self._cell, self._caption, self._item):
            if buf is not None:
                buf.append(data)


def _parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    assert page.stack == [], f"unclosed elements: {page.stack}"
    return page


@pytest.fixture(scope="module")
def summaries() -> list[dict[str, Any]]:
    sc = load_scenario("arlington")
    out = []
    for name in ("eco-cruise", "v2i"):
        s = dict(run_case(sc, get_case(name), backend="kinematic").summary)
        s.setdefault("case_number", get_case(name).number)
        out.append(s)
    return out


def _table_md(summaries: list[dict[str, Any]]) -> str:
    lines = [
        "Fuel of the ego per case.",
        "",
        "| Simulation Case Number | Simulation Scenario Name | Total Fuel Consumption [g] | % wrt Case #1 |",
        "|:---:|---|---:|---|",
    ]
    base = summaries[0]["fuel_g"]
    for s in summaries:
        pct = "-" if s is summaries[0] else f"{100.0 * (base - s['fuel_g']) / base:.2f}%"
        lines.append(f"| {s['case_number']} | {get_case(s['case']).title} | {s['fuel_g']:.2f} | {pct} |")
    return "\n".join(lines) + "\n"


FIGURES = {
    "fig11_v2i.png": "Figure 11: Eco-Cruise only vs Eco-Cruise + Eco-Stop + PaG",
    "figs/time_space.png": "Time-space diagram of cases 1 and 2",
}


def _write_images(out_dir: Path, names: list[str]) -> None:
    for name in names:
        (out_dir / name).parent.mkdir(parents=True, exist_ok=True)
        (out_dir / name).write_bytes(b"\x89PNG\r\n\x1a\n")


def test_report_holds_table_figures_summaries_and_notes(
    tmp_path: Path, summaries: list[dict[str, Any]]
) -> None:
    out_dir = tmp_path / "study"
    out_dir.mkdir()
    _write_images(out_dir, list(FIGURES))
    table_md = _table_md(summaries)
    notes = ["Seed 42; kinematic backend.", MALICIOUS]
    path = write_report(out_dir, table_md, summaries, FIGURES, notes)
    assert path == out_dir / REPORT_FILE_NAME and path.is_file()
    page = _parse(path)
    raw = path.read_text(encoding="utf-8")

    # the results table: header and every body row of the markdown, cell for cell
    expected = parse_pipe_table([ln for ln in table_md.splitlines() if ln.startswith("|")])
    results = page.tables[0]
    assert results[0] == expected.header
    assert results[1:] == expected.rows
    assert "Fuel of the ego per case." in "".join(page.text)
    classes = page.cell_classes[0]
    assert classes[1][0] == "center" and classes[1][2] == "num"  # the separator's alignment is kept

    # every figure: an <img> by its relative file name, and its caption
    imgs = {a["src"]: a.get("alt") for tag, a in page.start_tags if tag == "img"}
    assert imgs == {name: caption for name, caption in FIGURES.items()}
    assert page.captions == list(FIGURES.values())

    # the per-case summaries: fuel by both models, travel time, stops, violations, collisions, comfort
    fuel_table = next(t for t in page.tables if t[0][:3] == ["case", "backend", "fuel, paper model [g]"])
    for s, row in zip(summaries, fuel_table[1:], strict=True):
        cells = dict(zip(fuel_table[0], row, strict=True))
        assert cells["case"] == f"{s['case_number']}: {s['case']}"
        assert cells["fuel, paper model [g]"] == f"{s['fuel_g']:,.1f}"
        assert cells["fuel, SUMO HBEFA [g]"] == "n/a"  # the kinematic backend has no HBEFA model
        assert cells["travel time [s]"] == f"{s['travel_time_s']:,.1f}"
        assert cells["stops"] == str(s["stops"])
    safety = next(t for t in page.tables if "collisions" in t[0])
    for s, row in zip(summaries, safety[1:], strict=True):
        cells = dict(zip(safety[0], row, strict=True))
        assert cells["collisions"] == str(s["collisions"])
        assert cells["red-light violations"] == str(s["red_light_violations"])
        assert cells["STOP-sign violations"] == str(s["stop_sign_violations"])
        assert cells["max |jerk| [m/s³]"] == f"{s['max_abs_jerk_mps3']:,.1f}"
        assert cells["min accel [m/s²]"] == f"{s['min_accel_mps2']:,.2f}"
    modes = next(t for t in page.tables if t[0][0] == "mode")
    listed = {row[0] for row in modes[1:]}
    assert listed == set(summaries[0]["mode_time_s"]) | set(summaries[1]["mode_time_s"])

    # the notes, the malicious one as plain text: no script, no injected image, no raw markup
    assert page.items[-2:] == notes
    assert not any(tag == "script" for tag, _ in page.start_tags)
    assert sum(tag == "img" for tag, _ in page.start_tags) == len(FIGURES)
    assert "<script>alert" not in raw and "&lt;script&gt;" in raw

    # self-contained: inline style, nothing fetched from elsewhere
    assert any(tag == "style" for tag, _ in page.start_tags)
    assert not any(tag in ("link", "script") for tag, _ in page.start_tags)
    assert "http://" not in raw and "https://" not in raw
    assert sorted(p.name for p in out_dir.iterdir()) == ["fig11_v2i.png", "figs", REPORT_FILE_NAME]


def test_malicious_text_anywhere_is_escaped(tmp_path: Path, summaries: list[dict[str, Any]]) -> None:
    evil = copy.deepcopy(summaries[0])
    evil["case"] = MALICIOUS
    evil["mode_time_s"] = {MALICIOUS: 1.0}
    table_md = f"| case | note |\n|---|---|\n| 1 | {MALICIOUS} |\n"
    path = write_report(
        tmp_path, table_md, [evil], {"a.png": MALICIOUS}, [MALICIOUS], title=f"study {MALICIOUS}"
    )
    page = _parse(path)
    assert [tag for tag, _ in page.start_tags].count("img") == 1
    assert not any(tag == "script" for tag, _ in page.start_tags)
    assert all("onerror" not in attrs for _, attrs in page.start_tags)
    text = "".join(page.text)
    assert text.count(MALICIOUS) >= 5  # title, table cell, case name, mode, caption, note: shown as text


def test_safety_problems_stand_out_with_their_events(tmp_path: Path, summaries: list[dict[str, Any]]) -> None:
    bad = copy.deepcopy(summaries[1])
    bad["red_light_violations"] = 1
    bad["red_light_violation_events"] = [{"signal_id": "tl3", "t_s": 412.25}]
    bad["collisions"] = 1
    bad["collision_pairs"] = [["ego", "east.7"]]
    page = _parse(write_report(tmp_path, "", [summaries[0], bad], {}, []))
    safety_idx = next(i for i, t in enumerate(page.tables) if "collisions" in t[0])
    header = page.tables[safety_idx][0]
    good_row, bad_row = page.cell_classes[safety_idx][1], page.cell_classes[safety_idx][2]
    for col in ("collisions", "red-light violations"):
        j = header.index(col)
        assert "bad" in bad_row[j] and "bad" not in good_row[j]
    assert "bad" not in bad_row[header.index("STOP-sign violations")]
    events = " ".join(page.items)
    assert (
        "red light tl3 crossed at t = 412.2 s" in events or "red light tl3 crossed at t = 412.3 s" in events
    )
    assert "collision between ego and east.7" in events
    assert "No results table." in "".join(page.text) and "No figures." in "".join(page.text)


def test_figures_given_as_caption_to_file_and_missing_files_are_flagged(tmp_path: Path) -> None:
    _write_images(tmp_path, ["present.png"])
    figures = {"Figure 12: V2I and ACC": "present.png", "absent.png": "Figure 13: V2I and CACC"}
    page = _parse(write_report(tmp_path, "", [], figures, []))
    figs = [(a["src"], a.get("alt")) for tag, a in page.start_tags if tag == "img"]
    assert figs == [("present.png", "Figure 12: V2I and ACC"), ("absent.png", "Figure 13: V2I and CACC")]
    classes = [a.get("class") for tag, a in page.start_tags if tag == "figure"]
    assert classes == [None, "missing"]


def test_rewrite_replaces_the_page_atomically(tmp_path: Path, summaries: list[dict[str, Any]]) -> None:
    target = tmp_path / "out" / REPORT_FILE_NAME  # the folder does not exist yet
    write_report(tmp_path / "out", "| a |\n|---|\n| first |\n", summaries, {}, ["one"])
    write_report(tmp_path / "out", "| a |\n|---|\n| second |\n", summaries, {}, ["two"])
    page = _parse(target)
    assert page.tables[0] == [["a"], ["second"]] and "one" not in page.items
    assert [p.name for p in target.parent.iterdir()] == [REPORT_FILE_NAME]  # no temporary file left


def test_pipe_table_parsing_handles_escapes_ragged_rows_and_no_separator() -> None:
    t = parse_pipe_table(["| a | b |", "|---|--:|", r"| x \| y | 2 |", "| only |", "| 1 | 2 | 3 |"])
    assert t.header == ["a", "b", ""] and t.alignments == [None, "right", None]
    assert t.rows == [["x | y", "2", ""], ["only", "", ""], ["1", "2", "3"]]
    headerless = parse_pipe_table(["| 1 | 2 |", "| 3 | 4 |"])
    assert headerless.header == [] and headerless.rows == [["1", "2"], ["3", "4"]]


def test_every_run_gets_its_own_row_label(tmp_path: Path, summaries: list[dict[str, Any]]) -> None:
    runs = []
    for extra in ({"glosa_range_m": 100.0}, {"glosa_range_m": 300.0}, {}, {}, {"label": "my run"}):
        s = copy.deepcopy(summaries[1])
        s.update(case="sumo-glosa", case_number=None, **extra)
        runs.append(s)
    human = copy.deepcopy(summaries[0])
    human.update(case="human", case_number=0)
    page = _parse(write_report(tmp_path, "", [*runs, human], {}, []))
    fuel_table = next(t for t in page.tables if t[0][:2] == ["case", "backend"])
    assert [row[0] for row in fuel_table[1:]] == [
        "sumo-glosa (GLOSA 100 m)",
        "sumo-glosa (GLOSA 300 m)",
        "sumo-glosa",
        "sumo-glosa #2",
        "my run",
        "human",
    ]
