"""Figures written whole (grasp_state_monitor.viz.figure_file)."""

from grasp_state_monitor.viz.figure_file import write_png
from matplotlib.figure import Figure
import pytest


def test_a_figure_is_written_whole_or_not_at_all(tmp_path):
    """The PNG appears under its name only once complete; a failed write leaves nothing."""
    fig = Figure(figsize=(1, 1))
    fig.add_subplot().plot([0, 1], [0, 1])
    path = write_png(fig, tmp_path / 'sub' / 'f.png')
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert sorted(p.name for p in path.parent.iterdir()) == ['f.png']
    fig.text(0.5, 0.5, '$\\notacommand{$')   # mathtext that cannot be drawn: savefig raises
    with pytest.raises(ValueError):
        write_png(fig, tmp_path / 'sub' / 'g.png')
    assert sorted(p.name for p in path.parent.iterdir()) == ['f.png']


def test_outside_the_main_thread_sigint_is_left_alone():
    """A Dask worker's thread cannot set a signal handler: the drawing runs as it is."""
    import signal
    import threading

    from grasp_state_monitor.viz.figure_file import interrupt_held

    seen = []

    def draw():
        with interrupt_held():
            seen.append(signal.getsignal(signal.SIGINT))

    thread = threading.Thread(target=draw)
    thread.start()
    thread.join()
    assert seen == [signal.getsignal(signal.SIGINT)]
