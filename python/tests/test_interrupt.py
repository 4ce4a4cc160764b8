"""Ctrl-C stops a render within a second and hands back the partial image."""

import _thread
import threading
import time

import pytest

import glint


def test_keyboard_interrupt_returns_the_partial_render(repo):
    scene = glint.load(repo / "scenes" / "cornell.toml")
    threading.Timer(0.5, _thread.interrupt_main).start()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt) as e:
        glint.render(scene, integrator="path", spp=1_000_000, width=64, time_limit=60, aux=True, progress=False)
    took = time.monotonic() - start
    assert took < 1.5, f"took {took:.2f} s to stop"
    assert isinstance(e.value, glint.RenderInterrupted)
    r = e.value.result
    assert r.stats["reason"] == "cancelled" and r.stats["spp_mean"] > 0
    assert r.image.shape == (64, 64, 3) or r.image.shape[1] == 64


def test_text_progress_bar_only_on_a_terminal(small_scene, capsys):
    callback, close = glint._text_bar("x")
    assert callback is None  # pytest's stderr is not a terminal
    close()
