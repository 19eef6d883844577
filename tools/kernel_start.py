"""A pytest plugin for the notebook runs: a kernel that dies before it answers says why, and starts once more.

``make test`` loads it into its nbval sessions (``-p tools.kernel_start``).
nbval starts each notebook's kernel with its error output sent to
``/dev/null``, so a kernel that dies while starting leaves only "Kernel died
before replying to kernel_info". With five sessions and the library's tests
starting kernels side by side, one did, once in a run of about a hundred,
and nothing said why. A known race of this kind: jupyter_client chooses the
kernel's ports and releases them, the kernel binds them a moment later, and
another process starting at the same time can take one in between
(jupyter/jupyter_client#154).

Here the kernel's error output goes to a file instead. When the kernel dies
before answering, its last lines are printed and it is started once more; a
kernel that dies a second time fails the notebook as before, with those lines
in the error. A notebook whose kernel cannot start is never passed.
"""

from __future__ import annotations

import sys
import tempfile

import nbval.kernel

#: The last characters of a dead kernel's error output that are shown.
SHOWN = 3000

_start_new_kernel = nbval.kernel.start_new_kernel


def start_new_kernel(startup_timeout=60, kernel_name="python", **kwargs):
    """nbval's ``start_new_kernel``, with the kernel's error output kept, and one more try if it dies starting."""
    discarded = kwargs.pop("stderr", None)
    if discarded is not None:
        discarded.close()   # nbval's /dev/null, left open otherwise
    for attempt in (1, 2):
        # The kernel keeps its own copy of the file's descriptor: it goes on writing after the file is closed here.
        with tempfile.TemporaryFile("w+", prefix="kernel-errors-") as errors:
            try:
                return _start_new_kernel(startup_timeout=startup_timeout, kernel_name=kernel_name, stderr=errors,
                                         **kwargs)
            except RuntimeError as error:
                errors.flush()
                errors.seek(0)
                said = errors.read()[-SHOWN:].strip() or "(nothing)"
                if attempt == 2:
                    raise RuntimeError(f"{error}, twice; the kernel's error output ended:\n{said}") from error
                print(f"\ntools/kernel_start: {error}; its error output ended:\n{said}\nstarting it once more",
                      file=sys.stderr, flush=True)


nbval.kernel.start_new_kernel = start_new_kernel
