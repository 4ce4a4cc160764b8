"""Ctrl-C stops a render within a second and hands back the partial image."""

import _thread
import signal
import threading
import time

import pytest

import glint


@pytest.fixture
def default_sigint():
    # Ctrl-C must reach glint as Python's KeyboardInterrupt: an earlier test (a Dask cluster in
    # this process) may have installed another SIGINT handler, which interrupt_main() would call.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_keyboard_interrupt_returns_the_partial_render(repo, default_sigint):
    scene = glint.load(repo / "scenes" / "cornell.toml")
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        _thread.interrupt_main()

    threading.Timer(0.5, interrupt).start()
    with pytest.raises(KeyboardInterrupt) as e:
        glint.render(scene, integrator="path", spp=1_000_000, width=64, time_limit=60, aux=True, progress=False)
    took = time.monotonic() - sent[0]
    assert took < 1.0, f"took {took:.2f} s to stop after Ctrl-C"
    assert isinstance(e.value, glint.RenderInterrupted)
    r = e.value.result
    assert r.stats["reason"] == "cancelled" and r.stats["spp_mean"] > 0
    assert r.image.shape[1] == 64 and r.image.max() > 0


def test_ctrl_c_inside_the_progress_callback_is_an_interrupt_too(repo):
    # Ctrl-C while a progress bar draws raises KeyboardInterrupt inside the callback: that
    # stops the render with the partial image (RenderInterrupted), as a signal does, and the
    # callback is not called again.
    scene = glint.load(repo / "scenes" / "cornell.toml")
    calls = []

    def progress(done, total):
        calls.append(done)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(glint.RenderInterrupted) as e:
        glint.render(scene, integrator="path", spp=1_000_000, width=64, time_limit=60, aux=True, progress=progress)
    assert e.value.result.stats["reason"] == "cancelled"
    assert len(calls) == 3


def test_text_progress_bar_only_on_a_terminal(small_scene, capsys):
    callback, close = glint._text_bar("x")
    assert callback is None  # pytest's stderr is not a terminal
    close()


def test_default_progress_uses_tqdm_auto(small_scene, monkeypatch):
    # tqdm.auto picks the notebook widget in Jupyter and a text bar in a terminal.
    import sys
    import types

    bars = []

    class FakeBar:
        def __init__(self, total, **kw):
            self.total, self.n, self.closed = total, 0, False
            bars.append(self)

        def update(self, k):
            self.n += k

        def close(self):
            self.closed = True

    auto = types.ModuleType("tqdm.auto")
    auto.tqdm = FakeBar
    monkeypatch.setitem(sys.modules, "tqdm", types.ModuleType("tqdm"))
    monkeypatch.setitem(sys.modules, "tqdm.auto", auto)
    glint.render(small_scene, spp=2)
    assert len(bars) == 1 and bars[0].total == 40 * 24 * 2
    assert bars[0].n == bars[0].total and bars[0].closed
