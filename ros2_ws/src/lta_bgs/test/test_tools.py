"""The plot and benchmark entry points."""

import pytest

from lta_bgs import benchmark, plot


def test_plot_writes_a_png(tmp_path, capsys):
    out = tmp_path / "gaits.png"
    plot.main(["--gaits", "trot,Bound", "--transition", "trot:run", "--speed", "1.5",
               "--duration", "0.5", "-o", str(out)])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--gaits", "trot,gallop"], "unknown gait 'gallop'"),
    (["--transition", "trot-run"], "FROM:TO"),
    (["--transition", "trot:run", "--speed", "9"], "beyond the scheduler's limit"),
])
def test_plot_rejects_bad_arguments_clearly(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_info:
        plot.main([*argv, "-o", str(tmp_path / "x.png")])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_benchmark_times_a_tick():
    assert benchmark.time_per_tick(num_envs=4, ticks=20) > 0.0
