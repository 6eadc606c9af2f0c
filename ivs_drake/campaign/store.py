"""A campaign's folder, written while the campaign runs so that nothing finished is lost.

- Before any trial runs, the folder is created and checked: a file is written, flushed and
  removed, and the disk must have room for the campaign (:func:`check_writable`).
- ``campaign.json`` is written first, with the parameters and ``"complete": false``; at the
  end it is rewritten with the summary and ``"complete": true``.
- ``trials.csv`` gets its header first, then each row, appended and flushed as its trial
  finishes (in the order they finish). Ctrl-C, SIGTERM, a crash of the campaign's process or
  a full disk leave every finished row in it; a row cut short by a kill is dropped when the
  campaign is resumed. At the end trials.csv is rewritten sorted (atomically) and
  summary.md, summary.png (and sweeps.png) are written (:func:`.summary.write_outputs`).
- Resuming (``ivs-drake campaign ... --resume``): the folder's campaign.json must hold the
  same parameters (all but how the campaign runs: workers, scheduler, the scenario's source
  path), else it is refused naming what differs; the rows of trials.csv count as finished
  (rows with an error too: the same task gives the same error) and are not run again.

    folder = CampaignFolder.open("out/c", params, resume=False, runs=100)
    rows = run_campaign(..., skip=folder.finished_keys(), on_row=folder.append)
    folder.finish()
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from pathlib import Path

from .columns import COLUMNS, LATER_COLUMNS
from .rows import row_key
from .sampling import trial_noise_seed
from .summary import campaign_json, write_csv, write_outputs

#: Parameters that may differ when a campaign is resumed: how it runs, not what it runs.
RESUMABLE_DIFFERENCES = ("workers", "scheduler", "scenario_source")
#: Keys campaign.json gets from the outputs, not from the parameters.
OUTPUT_KEYS = ("complete", "redraws", "summary", "sweep_summary", "breakdown")
#: Parameters added since the first campaign.json files, with the value a file without
#: them means (the campaigns drawn before the option existed).
LATER_PARAMS = {("ranges", "stratify_roll"): False, ("ranges", "obstacles"): 0}
#: Columns read back as text (the others: empty -> None, True/False, int, float).
TEXT_COLUMNS = frozenset({"controller", "sweep", "level", "mode", "potentials", "status",
                          "plan_status", "plan_stage", "stage_one_status", "redraw_reasons",
                          "reconstruction_chosen_by", "obstacles",
                          "message", "error"})
#: Room the disk must have for a campaign: a base (the figures) plus some per run.
BASE_BYTES, BYTES_PER_RUN = 2_000_000, 2_000
#: The largest campaign.json read back (a campaign of MAX_TRIALS trials writes about 1 MB).
MAX_RECORD_BYTES = 64 * 2**20


def check_writable(out, runs: int) -> Path:
    """Create ``out`` and make sure files can be written there and the disk has room for
    ``runs`` rows (:data:`BASE_BYTES` + runs x :data:`BYTES_PER_RUN`); ValueError naming the
    folder and the reason otherwise."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ValueError(f"{out}: exists and is not a folder") from None
    except OSError as error:
        raise ValueError(f"{out}: cannot create the folder ({error.strerror})") from None
    try:
        with tempfile.NamedTemporaryFile(dir=out, prefix=".ivs-drake-probe-") as probe:
            probe.write(b"\0" * 4096)
            probe.flush()
            os.fsync(probe.fileno())
    except OSError as error:
        raise ValueError(f"{out}: cannot write there ({error.strerror})") from None
    free, need = shutil.disk_usage(out).free, BASE_BYTES + BYTES_PER_RUN * runs
    if free < need:
        raise ValueError(f"{out}: {free / 1e6:.2f} MB free on its disk; a campaign of {runs} "
                         f"runs needs about {need / 1e6:.1f} MB")
    return out


class CampaignFolder:
    """The open folder of a running campaign: ``rows`` (the finished rows, those read back
    on resume first), :meth:`append` as rows finish, :meth:`finish` at the end."""

    def __init__(self, out: Path, params: dict, rows: list[dict]):
        self.out, self.params, self.rows = out, params, rows
        self.csv_path = out / "trials.csv"
        self.resumed = len(rows)
        write_csv(rows, self.csv_path)  # on resume: without a row cut short
        self._stream = self.csv_path.open("a", newline="")
        self._writer = csv.DictWriter(self._stream, fieldnames=COLUMNS, extrasaction="raise")

    @classmethod
    def open(cls, out, params: dict, *, resume: bool, runs: int) -> CampaignFolder:
        """Check the folder (:func:`check_writable`), then start a new campaign there (it
        must hold none) or, with ``resume``, continue the one it holds (same parameters).
        ValueError with a one-line reason when it cannot."""
        json_path, csv_path = Path(out) / "campaign.json", Path(out) / "trials.csv"
        if resume and not json_path.is_file():  # (the folder is not created)
            raise ValueError(f"{out}: no campaign.json, no campaign to resume")
        out = check_writable(out, runs)
        if resume:
            recorded = _read_record(json_path)
            differences = param_differences(recorded, params)
            if differences:
                raise ValueError(f"{json_path}: the campaign there differs in "
                                 f"{'; '.join(differences)}: resume it with its own "
                                 "parameters, or choose another --out")
            rows = read_rows(csv_path) if csv_path.exists() else []
            check_rows(rows, params, csv_path)
        else:
            if _holds_a_campaign(json_path, csv_path):
                raise ValueError(f"{out}: holds a campaign already (trials.csv, "
                                 "campaign.json): --resume to continue it, or choose "
                                 "another --out")
            rows = []
        try:
            if not resume:
                _write_text(json_path, campaign_json({**params, "complete": False}))
            return cls(out, params, rows)
        except OSError as error:
            raise ValueError(f"{out}: cannot write there ({error.strerror})") from None

    def finished_keys(self) -> set[tuple]:
        """The keys (:func:`.rows.row_key`) of the finished rows."""
        return {row_key(row) for row in self.rows}

    def append(self, row: dict) -> None:
        """Append one finished row to trials.csv and flush it to the file (OSError when it
        cannot be written, e.g. a full disk: the rows before it stay in the file)."""
        self._writer.writerow({key: "" if row.get(key) is None else row[key]
                               for key in COLUMNS})
        self._stream.flush()
        self.rows.append(row)

    def close(self) -> None:
        """Close trials.csv. A row that could not be flushed (a full disk) is dropped: it
        is not in the file (or cut short there), and a resumed campaign runs it again."""
        try:
            self._stream.close()
        except OSError:
            pass

    def finish(self) -> dict[str, Path]:
        """Close trials.csv, sort ``rows`` and write every output (trials.csv sorted, the
        summaries, campaign.json complete); their paths by name."""
        self.close()
        self.rows = sort_rows(self.rows, self.params)
        return write_outputs(self.rows, {**self.params, "complete": True}, self.out)


def _read_record(path: Path) -> dict:
    """A folder's campaign.json; ValueError when it is unreadable or not a campaign's
    record (a mapping of its parameters)."""
    try:
        with path.open("rb") as stream:
            data = stream.read(MAX_RECORD_BYTES + 1)
        if len(data) > MAX_RECORD_BYTES:
            raise ValueError(f"larger than {MAX_RECORD_BYTES // 2**20} MB")
        recorded = json.loads(data.decode())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as error:
        raise ValueError(f"{path}: unreadable ({_cut(str(error))})") from None
    if not isinstance(recorded, dict):  # a file's content: bad input, not a type error
        got = _cut(json.dumps(recorded))
        raise ValueError(  # noqa: TRY004
            f"{path}: not a campaign's record, got {got}: choose another --out")
    return recorded


def check_rows(rows: list[dict], params: dict, path) -> None:
    """ValueError naming the first row of trials.csv (``path``) that is not one of the
    campaign's ``params``: a trial outside 0..trials-1, a controller or a sweep level it
    does not run, another campaign seed, mode or noise seed (rows of another campaign
    would be counted as done)."""
    levels = [(level["sweep"], level["label"]) for level in params.get("sweeps") or []] \
        or [(None, None)]
    trials, seed = int(params["trials"]), int(params["seed"])
    for row in rows:
        trial = int(row["trial"])
        name = (f"the row of trial {trial}, {row['controller']}"
                + (f", {row['sweep']} {row['level']}" if row["sweep"] is not None else ""))
        wrong = (f"trial {trial} is not in 0..{trials - 1}" if not 0 <= trial < trials else
                 f"the controller {row['controller']!r} is not one of the campaign's "
                 f"{params['controllers']}" if row["controller"] not in params["controllers"]
                 else f"the sweep level ({row['sweep']}, {row['level']}) is not one of the "
                 "campaign's" if (row["sweep"], row["level"]) not in levels else
                 f"its seed {row['seed']} is not the campaign's {seed}" if row["seed"] != seed
                 else f"its mode {row['mode']!r} is not the campaign's {params['mode']!r}"
                 if row["mode"] != params["mode"] else
                 f"its noise seed {row['noise_seed']} is not trial {trial}'s"
                 if row["noise_seed"] != trial_noise_seed(seed, trial) else None)
        if wrong:
            raise ValueError(f"{path}: {_cut(name)}: {_cut(wrong)}: it belongs to another "
                             "campaign; choose another --out")


def _cut(text: str, limit: int = 120) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def param_differences(recorded: dict, params: dict) -> list[str]:
    """What differs between a folder's campaign.json and ``params`` (ignoring
    :data:`RESUMABLE_DIFFERENCES` and :data:`OUTPUT_KEYS`), e.g. ["trials: 20 here, 30 in
    the folder"]."""
    ignored = set(RESUMABLE_DIFFERENCES) | set(OUTPUT_KEYS)
    mine = json.loads(campaign_json(params))
    recorded = json.loads(json.dumps(recorded))  # a copy, completed with LATER_PARAMS
    for (section, key), value in LATER_PARAMS.items():
        if isinstance(recorded.get(section), dict):
            recorded[section].setdefault(key, value)
    if isinstance(recorded.get("scenario_data"), dict):  # before the scenario's run section
        recorded["scenario_data"].setdefault("run", {"mode": recorded.get("mode")})
    out = []
    for key in sorted((set(mine) | set(recorded)) - ignored):
        here, there = mine.get(key), recorded.get(key)
        if here != there:
            scalar = not isinstance(here, (dict, list)) and not isinstance(there, (dict, list))
            out.append(f"{key}: {here!r} here, {there!r} in the folder" if scalar else key)
    return out


def read_rows(path) -> list[dict]:
    """The rows of a trials.csv (typed back: None, bool, int, float, text), without a last
    line cut short; one row per key (the last one). ValueError when its header is not
    :data:`.columns.COLUMNS` (one line: a file of an earlier version, without
    :data:`.columns.LATER_COLUMNS`, is named as such)."""
    path = Path(path)
    try:
        with path.open(newline="") as stream:
            text = stream.read()
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: unreadable ({error})") from None
    if text and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]  # the last line was cut short (a kill)
    lines = csv.reader(text.splitlines(keepends=True))
    try:
        return _typed_rows(path, lines)
    except csv.Error as error:  # e.g. a field longer than csv's limit (131 072 characters)
        raise ValueError(f"{path}: line {lines.line_num}: not a row of this version's "
                         f"trials.csv ({_cut(error)})") from None


def _typed_rows(path: Path, lines) -> list[dict]:
    """The rows of :func:`read_rows` from its csv reader."""
    header = next(lines, None)
    if header is None:
        return []
    if header == [key for key in COLUMNS if key not in LATER_COLUMNS]:
        raise ValueError(f"{path}: written by an earlier version of ivs_drake (without the "
                         f"columns {', '.join(LATER_COLUMNS)}), it cannot be resumed: run "
                         "the campaign again with another --out")
    if header != list(COLUMNS):
        raise ValueError(f"{path}: its columns are not this version's ({len(header)} columns, "
                         f"{len(COLUMNS)} expected)")
    rows = {}
    for fields in lines:
        if len(fields) != len(COLUMNS):
            continue
        try:
            row = {key: _parse(key, value) for key, value in zip(COLUMNS, fields)}
            rows[row_key(row)] = row
        except (TypeError, ValueError):
            continue
    return list(rows.values())


def sort_rows(rows: list[dict], params: dict) -> list[dict]:
    """Rows in the campaign's order: sweep level (as in params["sweeps"]), trial,
    controller (as in params["controllers"])."""
    levels = [(level["sweep"], level["label"]) for level in params.get("sweeps") or []] \
        or [(None, None)]
    controllers = list(params["controllers"])

    def key(row):
        level = (row["sweep"], row["level"])
        return (levels.index(level) if level in levels else len(levels), int(row["trial"]),
                controllers.index(row["controller"]) if row["controller"] in controllers
                else len(controllers))

    return sorted(rows, key=key)


def _holds_a_campaign(json_path: Path, csv_path: Path) -> bool:
    """True when the folder holds a finished row or a complete campaign (a campaign
    stopped before its first row may be started again: nothing would be lost)."""
    try:
        with csv_path.open(newline="") as stream:
            if sum(1 for _ in zip(range(2), stream)) > 1:
                return True
    except FileNotFoundError:
        pass
    except OSError:
        return True
    if not json_path.exists():
        return False
    try:
        return json.loads(json_path.read_text()).get("complete") is not False
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
        return True


def _parse(key: str, value: str):
    if value == "":
        return None
    if key in TEXT_COLUMNS:
        return value
    if value in ("True", "False"):
        return value == "True"
    try:
        return int(value)
    except ValueError:
        return float(value)


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
