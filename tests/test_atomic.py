from pathlib import Path

import pytest

from navigator.atomic import replaced_atomically, write_atomically


def test_a_written_file_is_whole_and_shareable(tmp_path: Path) -> None:
    path = tmp_path / "summary.json"
    write_atomically(path, b"{}\n")
    assert path.read_bytes() == b"{}\n"
    assert path.stat().st_mode & 0o777 == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "trajectory.png"
    path.write_bytes(b"old")

    def half_written_plot() -> None:
        with replaced_atomically(path) as temporary:
            assert temporary.suffix == ".png"  # writers that choose the format by it still can
            temporary.write_bytes(b"half")
            msg = "plot failed"
            raise RuntimeError(msg)

    with pytest.raises(RuntimeError, match="plot failed"):
        half_written_plot()
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.png"]
