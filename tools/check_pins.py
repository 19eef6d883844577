"""Ask the package index whether every pin of the course has a wheel for each Python and platform.

Called by `make check-pins` (it needs the network; `make test` does not). For every pin of
environment.txt and environment-test.txt it fetches the project's file list from the index's JSON
simple API (PEP 691: one small request per project, no wheel is downloaded) and checks that the
pinned version has a wheel that CPython 3.11, 3.12 and 3.13 can install on

* Linux x86_64 (manylinux, glibc 2.28 or older: Debian 10, Ubuntu 18.10, RHEL 8 and later),
* macOS arm64 (macOS 14) and macOS x86_64 (macOS 13),
* Windows amd64,

where a pure-Python wheel (``py3-none-any``) counts for all of them. A pin whose version has only
a source archive is a problem too: pip would have to build it, which needs a compiler for anything
that is not pure Python. Each problem is printed on one line (pin, Python, platform, why), then a
summary; the exit code is 1 if a problem is not one of ``KNOWN_EXCEPTIONS`` below, each of which
gives its reason.

The index is PyPI unless ``--index-url`` names another one that serves PEP 691 JSON. pip's own
configuration (extra indexes, find-links, constraints) plays no part: the question is what a
student's pip will find on the public index, not what this machine has on its disk.

    python tools/check_pins.py                      # both files, Python 3.11 to 3.13, all platforms
    python tools/check_pins.py --python 3.13 --platform windows-amd64
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from packaging.specifiers import InvalidSpecifier, SpecifierSet
from packaging.tags import compatible_tags, cpython_tags, mac_platforms
from packaging.utils import InvalidWheelFilename, canonicalize_name, parse_wheel_filename
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent
PIN_FILES = ("environment.txt", "environment-test.txt")
PYTHONS = ("3.11", "3.12", "3.13")
INDEX_URL = "https://pypi.org/simple/"
GLIBC_MINOR = 28   # manylinux_2_28 and older: what pip accepts on glibc 2.28


def _linux_platforms(arch: str, glibc_minor: int = GLIBC_MINOR) -> list[str]:
    tags = [f"manylinux_2_{minor}_{arch}" for minor in range(glibc_minor, 4, -1)]
    # The legacy aliases: manylinux2014 is 2_17, manylinux2010 is 2_12, manylinux1 is 2_5.
    return tags + [f"manylinux2014_{arch}", f"manylinux2010_{arch}", f"manylinux1_{arch}"]


#: The platforms a student may install on, each as the wheel platform tags pip accepts there.
PLATFORMS: dict[str, list[str]] = {
    "linux-x86_64": _linux_platforms("x86_64"),
    "macos-arm64": list(mac_platforms((14, 0), "arm64")),
    "macos-x86_64": list(mac_platforms((13, 0), "x86_64")),
    "windows-amd64": ["win_amd64"],
}


@dataclass(frozen=True)
class Known:
    """A problem we know of and accept, with the reason; ``"*"`` matches any Python or platform."""

    pin: str          # "name==version", as in the pin file: a new version is checked afresh
    python: str
    platform: str
    reason: str

    def covers(self, problem: Problem) -> bool:
        return (canonical_pin(self.pin) == canonical_pin(problem.pin)
                and self.python in ("*", problem.python) and self.platform in ("*", problem.platform))


_NO_INTEL_MAC = ("this release has macOS wheels for arm64 only; on an Intel Mac use Binder, Colab, "
                 "a JupyterHub or a Linux VM")

#: Problems that do not fail the check. Keep each one's reason current; remove it when it is gone.
KNOWN_EXCEPTIONS: tuple[Known, ...] = (
    Known("soupsieve==4.1.4", "3.11", "*", "needs Python 3.11.5 or later; Debian 12's python3 is 3.11.2, "
          "so the README asks for 3.11.5+"),
    # numba and llvmlite are what the fast engine needs; the other four come with jupyter_server,
    # nbconvert and mujoco. None of the six has an x86_64 macOS wheel at its pinned version.
    *(Known(pin, "*", "macos-x86_64", _NO_INTEL_MAC) for pin in (
        "numba==0.68.1", "llvmlite==0.50.0", "argon2-cffi-bindings==26.2.0", "turbohtml==1.16.5",
        "mujoco-core==4.0.1", "mujoco-studio==4.0.1")),
    # Test-only (lesson 10's Bullet cross-check): Bullet's PyPI release has wheels for Linux x86_64 up to
    # CPython 3.11; elsewhere pip builds it from its source (a C++ compiler), or test_urdf's Bullet checks skip.
    *(Known("pybullet==3.2.7", python, platform, "wheels for Linux x86_64 up to CPython 3.11 only; elsewhere "
            "pip builds it from source (a C++ compiler needed) and lesson 10 says how")
      for python, platform in (("3.11", "macos-arm64"), ("3.11", "macos-x86_64"), ("3.11", "windows-amd64"),
                               ("3.12", "*"), ("3.13", "*"))),
)


@dataclass(frozen=True)
class Problem:
    pin: str
    python: str
    platform: str
    why: str

    def line(self) -> str:
        return f"{self.pin:<28} Python {self.python}  {self.platform:<14} {self.why}"


def canonical_pin(pin: str) -> str:
    name, version = pin.split("==")
    return f"{canonicalize_name(name)}=={Version(version)}"


def read_pins(path: Path) -> list[str]:
    """The ``name==version`` lines of a pin file (comments, blank lines and ``-c``/``-r`` lines skipped).

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     f = Path(folder) / "pins.txt"
    ...     _ = f.write_text("# comment\\n-c environment.txt\\nnumpy==2.4.6\\n\\nJinja2==3.1.6  # why\\n")
    ...     read_pins(f)
    ['numpy==2.4.6', 'Jinja2==3.1.6']
    """
    pins = []
    for raw in path.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line or line.startswith("-"):
            continue
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*==[A-Za-z0-9.+!_-]+", line):
            raise ValueError(f"{path.name}: {raw!r} is not an exact pin name==version")
        pins.append(line)
    return pins


def supported_tags(python: str, platform: str) -> set[str]:
    """Every wheel tag CPython ``python`` accepts on ``platform``, as strings like ``cp313-cp313-win_amd64``.

    >>> tags = supported_tags("3.13", "windows-amd64")
    >>> sorted(t for t in tags if t.startswith(("cp313-cp313", "cp39-abi3", "py3-none")))
    ['cp313-cp313-win_amd64', 'cp39-abi3-win_amd64', 'py3-none-any', 'py3-none-win_amd64']
    """
    major, minor = (int(part) for part in python.split("."))
    interpreter = f"cp{major}{minor}"
    platforms = PLATFORMS[platform]
    tags = [*cpython_tags((major, minor), abis=[interpreter], platforms=platforms),
            *compatible_tags((major, minor), interpreter, platforms)]
    return {str(tag) for tag in tags}


def first_patch_allowed(requires_python: str | None, python: str) -> int | None:
    """The first patch release of ``python`` (3.11.0, 3.11.1, ...) that ``requires_python`` admits, or None.

    >>> first_patch_allowed(">=3.11.5", "3.11"), first_patch_allowed(">=3.12", "3.11"), first_patch_allowed(None, "3.11")
    (5, None, 0)
    """
    if not requires_python:
        return 0
    try:
        specifier = SpecifierSet(requires_python)
    except InvalidSpecifier:  # a few old releases carry junk here; pip ignores it too
        return 0
    return next((patch for patch in range(50) if specifier.contains(f"{python}.{patch}", prereleases=True)), None)


def check_pin(pin: str, files: list[dict], pythons, platforms) -> list[Problem]:
    """The problems of one pin, given its project's files as the JSON simple API lists them.

    >>> wheel = {"filename": "demo-1.0-cp312-cp312-win_amd64.whl"}
    >>> [p.why for p in check_pin("demo==1.0", [wheel], ["3.12", "3.13"], ["windows-amd64"])]
    ['no wheel for cp313 on windows-amd64 (has: cp312-cp312-win_amd64)']
    """
    name, version = pin.split("==")
    wanted = Version(version)
    wheels, sdists = [], []
    for entry in files:
        filename = entry["filename"]
        if filename.endswith(".whl"):
            try:
                _, wheel_version, _, tags = parse_wheel_filename(filename)
            except InvalidWheelFilename:
                continue
            if wheel_version == wanted:
                wheels.append((entry, {str(tag) for tag in tags}))
        elif _sdist_version(filename, name) == wanted:
            sdists.append(entry)
    if not wheels:
        why = ("no wheel, only a source archive (pip would build it)" if sdists
               else "this version is not on the index")
        return [Problem(pin, "*", "*", why)]
    problems = []
    for python in pythons:
        for platform in platforms:
            accepted = supported_tags(python, platform)
            tagged = [entry for entry, tags in wheels if tags & accepted]
            patches = {first_patch_allowed(entry.get("requires-python"), python) for entry in tagged}
            fits = [entry for entry in tagged if first_patch_allowed(entry.get("requires-python"), python) == 0]
            if tagged and not fits:
                needs = tagged[0].get("requires-python")
                first = min((patch for patch in patches if patch is not None), default=None)
                problems.append(Problem(pin, python, platform, (
                    f"Requires-Python {needs}: no {python} release can install it" if first is None else
                    f"Requires-Python {needs}: Python {python}.0 to {python}.{first - 1} cannot install it")))
            elif not fits:
                has = sorted({tag for _, tags in wheels for tag in tags})
                shown = ", ".join(has[:6]) + (f", ... ({len(has)} tags)" if len(has) > 6 else "")
                problems.append(Problem(pin, python, platform,
                                        f"no wheel for cp{python.replace('.', '')} on {platform} (has: {shown})"))
            elif all(entry.get("yanked") for entry in fits):
                problems.append(Problem(pin, python, platform, "its only fitting wheels are yanked"))
    return problems


def _sdist_version(filename: str, name: str) -> Version | None:
    for suffix in (".tar.gz", ".zip", ".tar.bz2", ".tgz"):
        if filename.endswith(suffix):
            stem = filename[: -len(suffix)]
            project, _, version = stem.rpartition("-")
            if canonicalize_name(project) == canonicalize_name(name):
                try:
                    return Version(version)
                except ValueError:
                    return None
    return None


def fetch_files(name: str, index_url: str, timeout: float = 60.0) -> tuple[list[dict], int]:
    """The project's files from a PEP 691 index, and how many bytes the answer took."""
    url = index_url.rstrip("/") + "/" + canonicalize_name(name) + "/"
    request = urllib.request.Request(url, headers={"Accept": "application/vnd.pypi.simple.v1+json"})
    for attempt in range(3):
        try:
            with urllib.request.urlopen(request, timeout=timeout) as response:
                body = response.read()
            return json.loads(body)["files"], len(body)
        except (OSError, ValueError):
            if attempt == 2:
                raise
            time.sleep(2 ** attempt)
    raise AssertionError("unreachable")


def split_known(problems, known=KNOWN_EXCEPTIONS):
    """``(new, accepted)``: the problems no exception covers, and the others with their reason."""
    new, accepted = [], []
    for problem in problems:
        reason = next((k.reason for k in known if k.covers(problem)), None)
        if reason is None:
            new.append(problem)
        else:
            accepted.append((problem, reason))
    return new, accepted


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", default=[str(ROOT / name) for name in PIN_FILES],
                        help="pin files (default: environment.txt and environment-test.txt)")
    parser.add_argument("--python", action="append", choices=PYTHONS, help="only this Python (repeatable)")
    parser.add_argument("--platform", action="append", choices=sorted(PLATFORMS), help="only this platform (repeatable)")
    parser.add_argument("--index-url", default=INDEX_URL, help=f"a PEP 691 index (default {INDEX_URL})")
    args = parser.parse_args(argv)
    pythons = args.python or list(PYTHONS)
    platforms = args.platform or list(PLATFORMS)
    pins = [pin for path in args.files for pin in read_pins(Path(path))]

    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=8) as pool:
        answers = list(pool.map(lambda pin: fetch_files(pin.split("==")[0], args.index_url), pins))
    fetched = sum(size for _, size in answers)
    problems = [problem for pin, (files, _) in zip(pins, answers)
                for problem in check_pin(pin, files, pythons, platforms)]
    new, accepted = split_known(problems)
    seconds = time.perf_counter() - start

    for problem in new:
        print(problem.line())
    for problem, reason in accepted:
        print(f"{problem.line()}  [known: {reason}]")
    print(f"checked {len(pins)} pins for Python {', '.join(pythons)} on {', '.join(platforms)}: "
          f"{len(new)} problem(s), {len(accepted)} known exception(s); "
          f"{len(pins)} index requests, {fetched / 1e6:.1f} MB, {seconds:.1f} s")
    return 1 if new else 0


if __name__ == "__main__":
    sys.exit(main())
