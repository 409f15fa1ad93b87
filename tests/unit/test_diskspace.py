"""granfrag.diskspace: what counts as a full disk, the plain message, the check before a write."""
import errno

import pytest

from granfrag import diskspace
from granfrag.atomic import write_text
from granfrag.diskspace import DiskFull, no_room_reason, size_text, writing


def test_sizes_in_words():
    assert size_text(999) == "999 bytes"
    assert size_text(8192) == "8.19 kB"
    assert size_text(12_345_678) == "12.3 MB"
    assert size_text(4_560_000_000) == "4.56 GB"


def test_which_errors_mean_no_room():
    assert no_room_reason(OSError(errno.ENOSPC, "x")) == "no space left on the device"
    assert no_room_reason(OSError(errno.EDQUOT, "x")) == "disk quota exceeded"
    assert no_room_reason(OSError(errno.EROFS, "x")) == "read-only file system"
    hdf5 = RuntimeError("Can't write data (file write failed: ..., errno = 28, error message = "
                        "'No space left on device', ...)")
    assert no_room_reason(hdf5) == "no space left on the device"
    assert no_room_reason(OSError(errno.EIO, "x")) is None
    assert no_room_reason(OSError(errno.EACCES, "x")) is None  # a read, say
    assert "not writable" in no_room_reason(OSError(errno.EACCES, "x"), write=True)
    assert no_room_reason(ValueError("errno = 28")) is None


def test_the_check_before_a_write_and_the_message(tmp_path, monkeypatch):
    monkeypatch.setattr(diskspace, "free_bytes", lambda p: 10_000)
    target = tmp_path / "a.txt"
    with pytest.raises(DiskFull) as caught:
        write_text(target, "x" * 20_000)
    assert str(caught.value) == (f"disk full: cannot write {target} (not enough free space; it "
                                 "needs about 20 kB, 10 kB free there)")
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary file
    write_text(target, "x" * 5_000)  # 5 kB + 4 kB + 2 % fits in 10 kB
    assert target.read_text() == "x" * 5_000


def test_an_enospc_inside_a_write_becomes_diskfull(tmp_path):
    with pytest.raises(DiskFull, match="disk quota exceeded; it needs more room"):
        with writing(tmp_path / "b.bin"):
            raise OSError(errno.EDQUOT, "Disk quota exceeded")
    with pytest.raises(OSError, match="Input/output"):
        with writing(tmp_path / "b.bin"):
            raise OSError(errno.EIO, "Input/output error")
