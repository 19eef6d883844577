"""tools/kernel_start.py: a notebook kernel that dies while starting says why, and is started once more."""

import os
from pathlib import Path

import nbval.kernel
import pytest

from tools import kernel_start

DIED = "Kernel died before replying to kernel_info"


def dying(times: int, calls: list):
    """A stand-in for nbval's start: its kernel writes an error and dies ``times`` times, then starts."""
    def start(startup_timeout, kernel_name, stderr, **kwargs):
        calls.append(kwargs)
        if len(calls) <= times:
            stderr.write(f"zmq.error.ZMQError: Address already in use (try {len(calls)})\n")
            stderr.flush()
            raise RuntimeError(DIED)
        return "manager", "client"
    return start


def test_a_kernel_that_dies_starting_says_why_and_starts_once_more(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(kernel_start, "_start_new_kernel", dying(1, calls))
    started = kernel_start.start_new_kernel(kernel_name="python", stderr=open(os.devnull, "w"), cwd="notebooks")
    assert started == ("manager", "client") and len(calls) == 2 and calls[1]["cwd"] == "notebooks"
    said = capsys.readouterr().err
    assert DIED in said and "Address already in use (try 1)" in said and "starting it once more" in said


def test_a_kernel_that_dies_twice_fails_with_what_it_said(monkeypatch):
    calls = []
    monkeypatch.setattr(kernel_start, "_start_new_kernel", dying(2, calls))
    with pytest.raises(RuntimeError, match="twice") as failure:
        kernel_start.start_new_kernel(kernel_name="python", stderr=open(os.devnull, "w"))
    assert "Address already in use (try 2)" in str(failure.value) and len(calls) == 2


def test_nbval_starts_its_kernels_through_it_and_a_real_kernel_answers():
    assert nbval.kernel.start_new_kernel is kernel_start.start_new_kernel
    manager, client = nbval.kernel.start_new_kernel(kernel_name=nbval.kernel.CURRENT_ENV_KERNEL_NAME,
                                                    stderr=open(os.devnull, "w"))
    try:
        assert manager.is_alive()
        # Unix sockets in the plugin's own folder: no TCP port for another process to take first.
        assert manager.transport == "ipc" and Path(manager.ip).parent == kernel_start.SOCKETS
        assert client.execute_interactive("x = 6 * 7", timeout=30)["content"]["status"] == "ok"
    finally:
        client.stop_channels()
        manager.shutdown_kernel(now=True)
