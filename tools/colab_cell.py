"""The first cell of every lesson: on Google Colab it sets the course up, anywhere else it does nothing.

Colab opens one notebook from GitHub, without the rest of the repository and without the course's
library. The cell below, plain Python that runs before ``twolink_lib`` exists, then

1. clones the repository next to the notebook (once; a rerun finds the clone, even from inside it),
2. installs the exact versions environment.txt pins for what the lessons import (numpy, scipy,
   matplotlib, numba and its llvmlite, python-control, sympy and its mpmath, ipympl) and the library,
   editable, from the clone; Colab's own Jupyter front-end packages (ipywidgets, ipykernel) are left
   as Colab has them,
3. stops with a request to restart the session if that replaced a package Colab had already imported
   (matplotlib is: its widget backend only appears after a restart),
4. changes into the clone's lesson folder, so ``Path.cwd().parent`` is the repository as in Jupyter,
5. turns on Colab's custom widget manager, which ipympl's figures and the sliders need.

Outside Colab (``"google.colab"`` not imported) it does nothing and prints nothing, so the same cell
stands first in every lesson, runs under nbval, and costs nothing in JupyterLab. Paste
``colab_cell()`` as the first code cell; tests/test_install.py runs it with a fake ``google.colab``.
Replace OWNER/REPO in ``REPOSITORY`` with the repository's GitHub address.
"""

REPOSITORY = "https://github.com/OWNER/REPO"

#: What the lessons import, by distribution name; the cell installs environment.txt's pin of each.
PACKAGES = ("numpy", "scipy", "matplotlib", "numba", "llvmlite", "control", "sympy", "mpmath", "ipympl")

_TEMPLATE = '''\
# Google Colab only: fetch the course and install its library (elsewhere this cell does nothing).
import sys

if "google.colab" in sys.modules:
    import importlib.metadata
    import os
    import subprocess
    from pathlib import Path

    REPOSITORY, FOLDER = "@REPOSITORY@", "@FOLDER@"
    PACKAGES = @PACKAGES@
    name = REPOSITORY.rstrip("/").rsplit("/", 1)[-1]
    here = Path.cwd()
    clone = next((p for p in (here, *here.parents) if p.name == name and (p / "twolink_lib").is_dir()), here / name)
    if not clone.is_dir():
        subprocess.run(["git", "clone", "--quiet", "--depth", "1", REPOSITORY, str(clone)], check=True)
    pins = dict(line.strip().split("==") for line in (clone / "environment.txt").read_text().splitlines()
                if "==" in line and not line.startswith("#"))
    pins = {key.lower(): value for key, value in pins.items()}

    def installed(package):
        try:
            return importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            return None

    before = {package: installed(package) for package in PACKAGES}
    wanted = [f"{package}=={pins[package]}" for package in PACKAGES if before[package] != pins[package]]
    if wanted or installed("twolink_lib") is None:
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", *wanted, "-e", str(clone)], check=True)
        replaced = [p for p in PACKAGES if p in sys.modules and installed(p) != before[p]]
        if replaced:
            raise SystemExit(f"Installed the course's versions of {', '.join(replaced)}, which this session had "
                             "already loaded: Runtime > Restart session, then run this cell again.")
    if str(clone) not in sys.path:
        sys.path.insert(0, str(clone))
    os.chdir(clone / FOLDER)
    from google.colab import output

    output.enable_custom_widget_manager()
    print(f"twolink_lib from {clone}, working in {FOLDER}/")
'''


def colab_cell(folder: str = "notebooks", repository: str = REPOSITORY) -> str:
    """The cell's source for a notebook in ``folder`` (``notebooks``, ``exercises`` or ``solutions``).

    >>> cell = colab_cell("exercises", "https://github.com/someone/twolink-course")
    >>> cell.splitlines()[0]
    '# Google Colab only: fetch the course and install its library (elsewhere this cell does nothing).'
    >>> '"https://github.com/someone/twolink-course", "exercises"' in cell
    True
    """
    return (_TEMPLATE.replace("@REPOSITORY@", repository).replace("@FOLDER@", folder)
            .replace("@PACKAGES@", repr(PACKAGES)))


#: The cell for the lessons in notebooks/, as it is pasted.
CELL = colab_cell()
