"""Every command of the README and docs/interface.md runs after the README's install alone.

The commands are read from the two documents, not kept here: every ``sstopt ...``
line of a shell block and every ```sstopt ...``` code span (the synopses of
docs/interface.md and the README's table, its examples and the commands its
prose quotes).  A synopsis becomes concrete invocations (:func:`invocations`):
its required words alone, then with every optional group, then once per further
alternative (``--method direct|indirect|auto``, ``[--workers N | --scheduler
ADDR]``); each placeholder (``DIR``, ``X``, ``KEY=VALUE``, ``SPEC.toml``, ...)
gets a value from :data:`PLACEHOLDERS`, and one the table does not know fails
the test, so that a newly documented command cannot go unrun.  A synopsis
ending in a bare ``...`` (``sstopt sweep status|export|sensitivity|plot DB
...``) names a family: each of its commands must have a synopsis of its own.

The install is the README's ``pip install -e .`` of a copy of this checkout
into a fresh venv that sees this machine's packages (``--system-site-packages``,
for the default dependencies of ``[project]``: numpy, scipy, CasADi, matplotlib;
each is checked to be installed); the optional extras' packages, which the
machine has too (the tests need them), are made unimportable there by a
``.pth`` hook, as on a machine that never installed them.  Where pip cannot
reach an index for its build backend, the editable install is written by hand
(the ``.pth`` path and the console script of ``[project.scripts]``), and the
test says so.  Then every command runs there, from the copy's folder, with an
empty compile cache (the default mode): no traceback anywhere, exit 0 or 1, or
exit 2 with one line naming the extra for the commands the README says need it.
"""

from __future__ import annotations

import itertools
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import time
import tomllib
import warnings
from pathlib import Path

import pytest

from test_cli_corpus import SWEEP_OK

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = ("README.md", "docs/interface.md")

#: Top-level modules of the optional extras' packages (pyproject's sweep, openmdao, test).
EXTRA_MODULES = ("dask", "distributed", "SALib", "pyarrow", "pandas", "psutil",
                 "openmdao", "hypothesis")

#: The commands the README says need an extra (checked against its text below).
NEEDS_EXTRA = {("sweep", "run"): "sweep", ("sweep", "export"): "sweep"}

#: The read-only sweep commands' database: three swept keys (``--at`` fixes the third).
SWEEP_TINY = SWEEP_OK.replace('[sampling]', '"mission.machf" = { values = [24.0, 25.0] }\n'
                              '[sampling]')

_BLOCKER = """
import sys
class _NotInstalled:
    # the optional extras' modules, as on a machine with the default install only
    names = set({names!r})
    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name.partition(".")[0] in cls.names:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, _NotInstalled)
"""


# ---------------------------------------------------------------------------
# The documented commands
# ---------------------------------------------------------------------------
def documented_commands() -> list[str]:
    """Every ``sstopt ...`` command of the two documents, whitespace normalised, in order."""
    found: list[str] = []
    for doc in DOCUMENTS:
        text = (ROOT / doc).read_text()
        for block in re.findall(r"```(?:bash|sh|console)\n(.*?)```", text, re.S):
            for line in block.splitlines():
                line = re.sub(r"\s#.*$", "", line) if not line.lstrip().startswith("#") else ""
                for part in line.split("&&"):
                    if part.strip().startswith("sstopt "):
                        found.append(" ".join(part.split()))
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        for m in re.finditer(r"`(sstopt [^`]+)`", prose):
            span = " ".join(m.group(1).split())
            if not re.search(r"[;']", span):         # a quoted message, not a command
                found.append(span)
    return list(dict.fromkeys(found))


def _tokens(synopsis: str) -> list:
    """Words and groups: ``"w"``, an optional group ``("opt", [[words of alternative], ...])``
    (``[a | b c]``) or a required choice ``("req", [...])`` (``(a | b c)``)."""
    out: list = []
    rest = synopsis
    while rest:
        rest = rest.lstrip()
        if not rest:
            break
        if rest[0] in "[(":
            depth, i = 0, 0
            while True:
                depth += {"[": 1, "]": -1, "(": 1, ")": -1}.get(rest[i], 0)
                if depth == 0:
                    break
                i += 1
            inner = rest[1:i]
            kind = "opt" if rest[0] == "[" else "req"
            out.append((kind, [alt.split() for alt in inner.split(" | ")]))
            rest = rest[i + 1:]
        else:
            word, _, rest = rest.partition(" ")
            out.append(word)
    return out


def _words_variants(words: list[str]) -> list[list[str]]:
    """``a|b|c`` words expanded: the first alternatives, then each further one once."""
    first = [w.split("|")[0] for w in words]
    out = [first]
    for i, w in enumerate(words):
        for alt in w.split("|")[1:]:
            out.append([*first[:i], alt, *first[i + 1:]])
    return out


def invocations(synopsis: str) -> list[list[str]]:
    """The concrete word lists of a synopsis (placeholders still in), without ``sstopt``.

    The required words alone; then with every optional group (first alternatives);
    then that, once per further alternative of a group or of an ``a|b`` word.
    """
    toks = _tokens(synopsis)[1:]
    groups = [t[1] for t in toks if not isinstance(t, str)]
    out: list[list[str]] = []

    def full(choice: dict[int, list[str]], optional: bool = True) -> list[str]:
        words, g = [], 0
        for t in toks:
            if isinstance(t, str):
                words.append(t)
            else:
                if optional or t[0] == "req":
                    words.extend(choice.get(g, t[1][0]))
                g += 1
        return words

    required = full({}, optional=False)     # a required choice: its first alternative
    for variant in _words_variants(required):
        out.append(variant)
    if groups:
        for variant in _words_variants(full({})):
            out.append(variant)
        for g, alts in enumerate(groups):
            for alt in alts[1:]:
                out.extend(_words_variants(full({g: alt})))
    unique = []
    for words in out:
        # a bare "..." repeats or elides; after an option it is that option's value
        words = [w for i, w in enumerate(words)
                 if w != "..." or (i and words[i - 1].startswith("--"))]
        if words not in unique:
            unique.append(words)
    return unique


def _family(synopsis: str) -> list[tuple[str, ...]] | None:
    """The commands of a family synopsis (ending in a bare ``...``), else None."""
    toks = _tokens(synopsis)
    if toks[-1] != "..." or not all(isinstance(t, str) for t in toks):
        return None
    heads = [t for t in toks[1:] if not t.isupper() and t != "..."]
    return [tuple(c) for c in itertools.product(*(h.split("|") for h in heads))]


class Concrete:
    """Values for the placeholders, per option or position (fresh output paths each time)."""

    def __init__(self, work: Path) -> None:
        self.work, self.n = work, 0

    def fresh(self, suffix: str = "") -> str:
        self.n += 1
        return str(self.work / "runs" / f"o{self.n}{suffix}")

    def value(self, word: str, option: str | None, words: list[str]) -> str:
        ex = self.work / "examples"
        fmt = words[words.index("--format") + 1] if "--format" in words else "parquet"
        table = {
            ("--config", "X"): "high-ld",
            ("--set", "KEY=VALUE"): "mission.q_max_psf=3000",
            ("--set", "..."): "mission.q_max_psf=3000",
            ("--at", "KEY=VALUE"): "mission.machf=25.0",
            ("--jobs", "N"): "2",
            ("--switch-trade-points", "M,..."): "22",
            ("--workers", "N"): "2",
            ("--scheduler", "ADDR"): "tcp://127.0.0.1:1",
            ("--scheduler", "tcp://HOST:PORT"): "tcp://127.0.0.1:1",
            ("--objective", "OBJ"): "min-heat-load",
            ("--sweep", "NAME"): "w",
            ("--output", "COLUMN"): "W_ratio",
            ("--z", "COLUMN"): "W_ratio",
            ("--x", "KEY"): "vehicle.aero.CD0",
            ("--y", "KEY"): "vehicle.propulsion.C3_per_ft",
            (None, "SWEEP.toml"): str(ex / "sweep_baseline.toml"),
            (None, "SPEC.toml"): str(ex / "size_engine_heat.toml"),
            (None, "DB"): str(self.work / "tiny.sqlite"),
        }
        if (option, word) in table:
            return table[(option, word)]
        if option == "--out" and word == "DIR":
            return self.fresh()
        if option == "--out" and word == "PNG":
            return self.fresh(".png")
        if option == "--out" and word == "FILE":
            return self.fresh("." + fmt)
        if option == "--db" and word == "FILE":
            return self.fresh(".sqlite")
        raise KeyError(f"no concrete value for {word!r} after {option!r}")

    def argv(self, words: list[str]) -> list[str]:
        """``words`` with every placeholder replaced (see :meth:`value`)."""
        out = []
        for i, w in enumerate(words):
            option = words[i - 1] if i and words[i - 1].startswith("--") else None
            placeholder = (w.isupper() or w.endswith(".toml") and w[0].isupper()
                           or w in ("KEY=VALUE", "tcp://HOST:PORT")
                           or (w == "..." and option == "--set"))
            out.append(self.value(w, option, words) if placeholder else w)
        return out


def concrete_commands(work: Path) -> tuple[list[tuple[str, list[str], str | None]], set]:
    """``(document line, argv, stdout file)`` of every documented command, and the families."""
    conc = Concrete(work)
    runs, families, seen = [], set(), []
    for synopsis in documented_commands():
        fam = _family(synopsis)
        if fam is not None:
            families.update(fam)
            continue
        redirect = None
        if " > " in synopsis:
            synopsis, _, redirect = synopsis.partition(" > ")
            redirect = redirect.strip()
        for words in invocations(synopsis):
            if any(words == w and redirect == r for _, w, r in seen):
                continue                    # the same command documented twice runs once
            seen.append((synopsis, words, redirect))
            runs.append((synopsis, conc.argv(words), redirect))
    return runs, families


def _command_of(argv: list[str]) -> tuple[str, ...]:
    return tuple(argv[:2]) if argv[0] in ("sweep", "config") else (argv[0],)


def test_the_commands_are_read_from_both_documents(tmp_path):
    """The extraction finds what the documents show (a check of the reader, fast)."""
    commands = documented_commands()
    readme, interface = ((ROOT / d).read_text() for d in DOCUMENTS)
    # every synopsis heading of docs/interface.md and every command line of the README table
    for m in re.finditer(r"^### `(sstopt [^`]+)`", interface, re.M):
        assert " ".join(m.group(1).split()) in commands
    assert "sstopt config show --config high-ld > mine.toml" in commands
    assert "sstopt solve --set mission.q_max_psf=3000 --out q3000/" in commands
    runs, families = concrete_commands(tmp_path)
    argvs = [argv for _, argv, _ in runs]
    assert any(a[:9] == ["solve", "--config", "high-ld", "--set", "mission.q_max_psf=3000",
                         "--method", "indirect", "--objective", "min-heat-load"]
               for a in argvs)
    assert ["solve", "--objective", "min-heat-load"] in argvs
    assert any(a[:2] == ["sweep", "run"] and "--scheduler" in a for a in argvs)
    assert any(a[:2] == ["sweep", "export"] and "csv" in a for a in argvs)
    assert ("sweep", "plot") in families
    # every command named anywhere in the two documents is run
    named = {tuple(m.group(1).split()) for m in re.finditer(
        r"sstopt ((?:config|sweep) \w+|table1|figures|solve|reproduce|tabulate|size)\b",
        readme + interface)}
    assert named <= {_command_of(a) for a in argvs}, named - {_command_of(a) for a in argvs}
    for fam in families:            # each command of a family has its own synopsis
        assert any(tuple(a[:len(fam)]) == fam for a in argvs), fam
    # the README says which commands need an extra
    text = " ".join(readme.split())
    assert "except `sweep run` and `sweep export`, which need the `sweep` extra" in text


# ---------------------------------------------------------------------------
# The install and the runs
# ---------------------------------------------------------------------------
def _venv(tmp_path: Path) -> tuple[Path, Path, str]:
    work = tmp_path / "checkout"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    shutil.copytree(ROOT / "src", work / "src", ignore=ignore)
    shutil.copytree(ROOT / "examples", work / "examples", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, work / name)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)],
                   check=True, timeout=300)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], check=True, capture_output=True, text=True
                               ).stdout.strip())
    (site / "_sstopt_default_install.py").write_text(
        textwrap.dedent(_BLOCKER.format(names=EXTRA_MODULES)))
    (site / "_sstopt_default_install.pth").write_text("import _sstopt_default_install\n")
    # the README's install: pip install -e . (pip's build backend comes from its index)
    pip = subprocess.run([py, "-m", "pip", "install", "-e", "."], cwd=work,
                         capture_output=True, text=True, timeout=900)
    if pip.returncode == 0:
        return work, venv, "pip install -e ."
    warnings.warn(f"pip install -e . failed (no index?); the editable install is written "
                  f"by hand: {pip.stderr.strip().splitlines()[-1:]}", stacklevel=1)
    (site / "_sstopt_checkout.pth").write_text(f"{work / 'src'}\n")
    project = tomllib.loads((work / "pyproject.toml").read_text())["project"]
    for name, target in project["scripts"].items():
        module, func = target.split(":")
        script = venv / "bin" / name
        script.write_text(f"#!{py}\nimport sys\nfrom {module} import {func}\n"
                          f"sys.exit({func}())\n")
        script.chmod(0o755)
    return work, venv, "by hand"


def _env(tmp_path: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "SSTOPT_COMPILE")}
    env.update(SSTOPT_CACHE_DIR=str(tmp_path / "cache"))
    return env


@pytest.mark.slow
@pytest.mark.timeout(3600)          # about forty commands, the whole study among them
def test_every_documented_command_runs_after_the_default_install(tmp_path):
    work, venv, how = _venv(tmp_path)
    env = _env(tmp_path)
    sstopt = venv / "bin" / "sstopt"
    py = venv / "bin" / "python"
    # the package and its dependencies come from the venv, the extras are absent there
    probe = subprocess.run([py, "-c", "import sstopt, numpy, scipy, casadi, matplotlib\n"
                            "print(sstopt.__file__)\n"
                            "try:\n import pandas\nexcept ImportError: print('no pandas')"],
                           env=env, capture_output=True, text=True, timeout=120, check=True)
    assert probe.stdout.splitlines() == [str(work / "src" / "sstopt" / "__init__.py"),
                                         "no pandas"], (how, probe.stdout)
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert set(declared["optional-dependencies"]) >= {"sweep", "openmdao"}
    names = [re.split(r"[<>=\[ ]", r, maxsplit=1)[0] for r in declared["dependencies"]]
    check = subprocess.run([py, "-c", "import importlib.metadata as m, sys\n"
                            "print([m.version(n) for n in sys.argv[1:]])", *names],
                           env=env, capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stderr        # every default dependency is installed
    # the databases the read-only sweep commands read, written with the full environment:
    # the tiny one of the synopses, and the README's own sweep (its `sweep plot` example)
    full = {**env, "PYTHONPATH": str(ROOT / "src"), "SSTOPT_COMPILE": "off"}
    (work / "tiny.toml").write_text(SWEEP_TINY)
    for spec, db in ((work / "tiny.toml", work / "tiny.sqlite"),
                     (work / "examples" / "sweep_baseline.toml", work / "sweep.sqlite")):
        subprocess.run([sys.executable, "-m", "sstopt", "sweep", "run", str(spec), "--db",
                        str(db), "--workers", "1", "--quiet"], check=True, timeout=900,
                       capture_output=True, env=full, cwd=work)
    sweep_db = (work / "sweep.sqlite").read_bytes()

    runs, _families = concrete_commands(work)
    (work / "runs").mkdir()
    failures = []
    for line, argv, redirect in runs:
        start = time.perf_counter()
        run = subprocess.run([str(sstopt), *argv], env=env, cwd=work, capture_output=True,
                             text=True, timeout=1800)
        where = f"{line!r} as {shlex.join(argv)}"
        print(f"{time.perf_counter() - start:7.1f} s  exit {run.returncode}  {where}")
        extra = NEEDS_EXTRA.get(_command_of(argv))
        lines = run.stderr.strip().splitlines()
        if "Traceback" in run.stderr + run.stdout:
            failures.append(f"{where}: traceback\n{run.stderr[-1500:]}")
        elif extra is None and run.returncode not in (0, 1):
            failures.append(f"{where}: exit {run.returncode}\n{run.stderr[-1500:]}")
        elif extra is not None and not (run.returncode == 2 and len(lines) == 1
                                        and f"pip install 'sstopt[{extra}]'" in lines[0]):
            failures.append(f"{where}: not one line naming the extra {extra!r}: "
                            f"exit {run.returncode}\n{run.stderr[-1500:]}")
        if redirect:
            (work / redirect).write_text(run.stdout)
        # the README's sweep run (the extra) must not have touched the README's database
        assert (work / "sweep.sqlite").read_bytes() == sweep_db, where
    assert not failures, "\n\n".join(failures)
    assert (work / "out" / "report.html").is_file()
    assert (work / "q3000" / "report.md").is_file()
    assert (work / "carpet.png").is_file()
    # the TOML that `config show > mine.toml` wrote reads back
    again = subprocess.run([str(sstopt), "config", "show", "--config", "mine.toml"], env=env,
                           cwd=work, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    # the README's Python example runs too
    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    run = subprocess.run([str(py), "-c", block.group(1)], env=env, cwd=work,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr[-2000:]
