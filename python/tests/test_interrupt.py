"""Ctrl-C stops a render within a second and hands back the partial image."""

import _thread
import threading
import time

import pytest

import glint


def test_keyboard_interrupt_returns_the_partial_render(repo):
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


def test_text_progress_bar_only_on_a_terminal(small_scene, capsys):
    callback, close = glint._text_bar("x")
    assert callback is None  # pytest's stderr is not a terminal
    close()
