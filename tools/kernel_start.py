"""A pytest plugin for the notebook runs: kernels on sockets no other process can take, and a death explained.

``make test`` loads it into its nbval sessions (``-p tools.kernel_start``).
nbval starts each kernel on TCP ports that jupyter_client chooses and
releases; the kernel binds them a moment later, and another process starting
at the same time can take one in between (jupyter/jupyter_client#154). With
five sessions and the library's tests starting kernels side by side, that
happened here: "Address already in use" in the kernel, which then either died
("Kernel died before replying to kernel_info") or left nbval blocked for ever
sending to the port's new owner.

So the kernels here use jupyter_client's ``ipc`` transport: Unix sockets
under a folder of this process's own, one name per kernel, which nothing
else can take. And nbval sends a kernel's error output to ``/dev/null``;
here it goes to a file, and a kernel that dies while starting has its last
lines printed and is started once more. A kernel that dies a second time
fails the notebook as before, with those lines in the error.
"""

from __future__ import annotations

import atexit
import shutil
import sys
import tempfile
import uuid
from pathlib import Path

import nbval.kernel
from jupyter_client import KernelManager

#: The last characters of a dead kernel's error output that are shown.
SHOWN = 3000

#: The folder of this session's kernels' sockets (a Unix socket's path must stay under about 100 bytes).
SOCKETS = Path(tempfile.mkdtemp(prefix="twolink-kernels-"))
atexit.register(shutil.rmtree, SOCKETS, ignore_errors=True)


def _start_new_kernel(startup_timeout=60, kernel_name="python", **kwargs):
    """nbval's own start of a kernel, on Unix sockets named for this kernel alone."""
    manager = KernelManager(kernel_name=kernel_name, kernel_spec_manager=nbval.kernel.NbvalKernelspecManager(),
                            transport="ipc", ip=str(SOCKETS / uuid.uuid4().hex[:12]))
    manager.start_kernel(**kwargs)
    client = manager.client()
    client.start_channels()
    try:
        client.wait_for_ready(timeout=startup_timeout)
    except RuntimeError:
        client.stop_channels()
        manager.shutdown_kernel(now=True)
        raise
    return manager, client


def start_new_kernel(startup_timeout=60, kernel_name="python", **kwargs):
    """nbval's ``start_new_kernel`` on Unix sockets, with the kernel's error output kept, and one more try if
    it dies starting."""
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
