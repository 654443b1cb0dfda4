"""The OpenCV camera driver, on small MJPG videos the tests write and on fake captures."""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navigator.config import CameraParams, CameraRigParams
from navigator.drivers.camera import (
    Camera,
    CameraError,
    CameraRig,
    CameraSource,
    Capture,
    CaptureParams,
    SourceKind,
)
from navigator.types import CameraFrame, UInt8Array

WIDTH, HEIGHT = 64, 48


def write_video(
    path: Path, values: Sequence[int], width: int = WIDTH, height: int = HEIGHT
) -> Path:
    """One flat grey frame per value (MJPG keeps a flat frame's level within a few units)."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 15.0, (width, height))
    assert writer.isOpened(), "OpenCV cannot write MJPG .avi here"
    for value in values:
        writer.write(np.full((height, width, 3), value, np.uint8))
    writer.release()
    return path


def level(frame: CameraFrame | None) -> float:
    assert frame is not None
    return float(frame.image.mean())


def file_camera(path: Path, camera_id: str = "left", *, loop: bool = False) -> Camera:
    return Camera(camera_id, CameraSource.parse(path, loop=loop), width=WIDTH, height=HEIGHT)


VALUES = [20, 40, 60, 80, 100, 120, 140, 160, 180, 200]


# --- sources -------------------------------------------------------------------------------


def test_config_values_parse_to_index_device_or_file() -> None:
    assert CameraSource.parse("0") == CameraSource(SourceKind.INDEX, index=0)
    assert CameraSource.parse(2) == CameraSource(SourceKind.INDEX, index=2)
    assert CameraSource.parse(" 1 ") == CameraSource(SourceKind.INDEX, index=1)
    assert CameraSource.parse("/dev/video2") == CameraSource(SourceKind.DEVICE, path="/dev/video2")
    assert CameraSource.parse("run/left.avi", loop=True) == CameraSource(
        SourceKind.FILE, path="run/left.avi", loop=True
    )
    assert CameraSource.parse(Path("left.mp4")).kind is SourceKind.FILE
    assert not CameraSource.parse("left.mp4").loop
    assert str(CameraSource.parse("0")) == "index 0"
    assert str(CameraSource.parse("/dev/video2")) == "/dev/video2"
    assert CameraSource.parse("0").live
    assert not CameraSource.parse("left.mp4").live


@pytest.mark.parametrize("spec", ["", "  ", -1, True, 1.5])
def test_unusable_config_values_are_refused(spec: object) -> None:
    with pytest.raises(CameraError, match="camera source"):
        CameraSource.parse(spec)  # type: ignore[arg-type]


@given(st.integers(min_value=0, max_value=10**6))
def test_an_index_parses_the_same_as_its_digits(index: int) -> None:
    assert CameraSource.parse(str(index)) == CameraSource.parse(index)
    assert CameraSource.parse(index).index == index


def test_capture_params_are_checked() -> None:
    with pytest.raises(CameraError, match="reconnect_min"):
        CaptureParams(reconnect_min=3.0, reconnect_max=2.0)
    with pytest.raises(CameraError, match="fourcc"):
        CaptureParams(fourcc="MJPEG")
    with pytest.raises(CameraError, match="fps"):
        CaptureParams(fps=math.nan)


# --- a video file --------------------------------------------------------------------------


def test_a_file_gives_every_frame_in_order_then_ends(tmp_path: Path) -> None:
    path = write_video(tmp_path / "left.avi", VALUES)
    with file_camera(path) as camera:
        frames = [camera.read() for _ in range(len(VALUES))]
        assert camera.read() is None
        assert camera.read() is None
        stats = camera.stats
    assert [level(f) for f in frames] == pytest.approx(VALUES, abs=4)
    assert all(f is not None and f.camera_id == "left" for f in frames)
    assert all(f is not None and f.image.shape == (HEIGHT, WIDTH, 3) for f in frames)
    assert all(f is not None and f.image.dtype == np.uint8 for f in frames)
    assert stats.frames == len(VALUES)
    assert stats.ended
    assert stats.losses == 1  # the end of the file
    assert stats.reconnects == 0
    assert stats.dropped_frames == 0  # an ended file drops nothing: it has nothing more


def test_frames_are_stamped_with_the_host_monotonic_clock_at_grab(tmp_path: Path) -> None:
    path = write_video(tmp_path / "left.avi", VALUES)
    before = time.monotonic()
    with file_camera(path) as camera:
        stamps = [frame.stamp for frame in iter(camera.read, None)]
    after = time.monotonic()
    assert len(stamps) == len(VALUES)
    assert all(b > a for a, b in itertools.pairwise(stamps))
    assert before <= stamps[0]
    assert stamps[-1] <= after


def test_the_stamp_is_taken_at_the_grab_not_at_the_retrieve(tmp_path: Path) -> None:
    ticks = iter(range(100))
    camera = Camera(
        "left",
        CameraSource.parse(write_video(tmp_path / "left.avi", VALUES)),
        width=WIDTH,
        height=HEIGHT,
        clock=lambda: float(next(ticks)),
    )
    with camera:
        assert camera.grab()
        stamp_at_grab = next(ticks) - 1  # the clock's last value, read at the grab
        frame = camera.retrieve()
    assert frame is not None
    assert frame.stamp == stamp_at_grab


def test_a_looping_file_plays_again_and_counts_the_reopen(tmp_path: Path) -> None:
    path = write_video(tmp_path / "left.avi", VALUES)
    n = len(VALUES)
    with file_camera(path, loop=True) as camera:
        frames = [camera.read() for _ in range(2 * n + 3)]
        stats = camera.stats
    assert all(f is not None for f in frames)  # the reopen happens within the read
    expected = VALUES * 2 + VALUES[:3]
    assert [level(f) for f in frames] == pytest.approx(expected, abs=4)
    assert stats.losses == 2
    assert stats.reconnects == 2
    assert stats.dropped_frames == 0
    assert not stats.ended
    assert stats.frames == 2 * n + 3


def test_a_file_of_another_size_than_the_calibration_is_refused_at_open(tmp_path: Path) -> None:
    path = write_video(tmp_path / "left.avi", VALUES[:3], width=80, height=60)
    camera = Camera("left", CameraSource.parse(path))  # calibrated for 640 x 480
    with pytest.raises(CameraError) as raised:
        camera.open()
    assert str(raised.value) == (
        f"camera left ({path}): frames are 80x60, the calibration is for 640x480 "
        "(calibrate this camera, or set its width and height)"
    )
    assert not camera.stats.connected


# --- devices that do not exist or do not answer ----------------------------------------------


def test_a_device_path_that_does_not_exist_names_the_camera_and_the_device() -> None:
    camera = Camera("front-left", CameraSource.parse("/dev/video7-not-here"))
    with pytest.raises(CameraError) as raised:
        camera.open()
    assert (
        str(raised.value)
        == "camera front-left (/dev/video7-not-here): cannot open (no such device)"
    )


def test_a_device_index_that_does_not_open_names_the_camera_and_the_index() -> None:
    camera = Camera("right", CameraSource.parse(97))
    with pytest.raises(CameraError, match=r"^camera right \(index 97\): cannot open$"):
        camera.open()


def test_a_missing_video_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "nothing.avi"
    with pytest.raises(CameraError, match=r"nothing\.avi\): cannot open \(no such file\)"):
        file_camera(path).open()


def test_reading_a_camera_that_is_not_open_is_an_error(tmp_path: Path) -> None:
    camera = file_camera(write_video(tmp_path / "left.avi", VALUES))
    with pytest.raises(CameraError, match="not open"):
        camera.read()
    camera.open()
    camera.close()
    with pytest.raises(CameraError, match="not open"):
        camera.read()


class FakeDevice:
    """A device the test plugs and unplugs: open and grab succeed only while plugged."""

    def __init__(self, width: int = WIDTH, height: int = HEIGHT) -> None:
        self.plugged = True
        self.answers = True  # opens but gives no frame when False
        self.width = width
        self.height = height
        self.opens = 0
        self.released = 0
        self.settings: dict[int, float] = {}

    def opener(self, source: CameraSource) -> FakeCapture:
        assert source.live
        self.opens += 1
        return FakeCapture(self, self.plugged)


class FakeCapture:
    def __init__(self, device: FakeDevice, opened: bool) -> None:
        self.device = device
        self.opened = opened

    def isOpened(self) -> bool:  # noqa: N802 -- OpenCV's name
        return self.opened

    def grab(self) -> bool:
        return self.opened and self.device.plugged and self.device.answers

    def retrieve(self) -> tuple[bool, UInt8Array]:
        d = self.device
        return True, np.zeros((d.height, d.width, 3), np.uint8)

    def get(self, prop_id: int, /) -> float:
        return 0.0 * prop_id  # a device reports nothing; its first frame is checked

    def set(self, prop_id: int, value: float, /) -> bool:
        self.device.settings[prop_id] = value
        return True

    def release(self) -> None:
        self.opened = False
        self.device.released += 1


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def fake_camera(device: FakeDevice, clock: Callable[[], float] = time.monotonic) -> Camera:
    return Camera(
        "left",
        CameraSource.parse("/dev/null"),  # exists, so the fake opener is asked
        width=WIDTH,
        height=HEIGHT,
        params=CaptureParams(reconnect_min=0.125, reconnect_max=0.5),  # exact in binary
        clock=clock,
        opener=device.opener,
    )


def test_a_device_is_asked_for_the_calibrated_size_rate_format_and_a_short_queue() -> None:
    device = FakeDevice()
    with fake_camera(device):
        pass
    assert device.settings[cv2.CAP_PROP_FRAME_WIDTH] == WIDTH
    assert device.settings[cv2.CAP_PROP_FRAME_HEIGHT] == HEIGHT
    assert device.settings[cv2.CAP_PROP_FPS] == 15.0
    assert device.settings[cv2.CAP_PROP_BUFFERSIZE] == 1.0
    assert device.settings[cv2.CAP_PROP_FOURCC] == cv2.VideoWriter.fourcc(*"MJPG")


def test_a_device_that_opens_but_gives_no_frame_is_refused_at_open() -> None:
    device = FakeDevice()
    device.answers = False
    with pytest.raises(CameraError, match=r"^camera left \(/dev/null\): cannot open \(it opened"):
        fake_camera(device).open()
    assert device.released == 1


def test_a_device_delivering_another_size_is_refused_at_open() -> None:
    with pytest.raises(CameraError, match="frames are 32x24, the calibration is for 64x48"):
        fake_camera(FakeDevice(width=32, height=24)).open()


def test_a_lost_device_is_reopened_with_backoff_and_never_raises() -> None:
    device = FakeDevice()
    clock = FakeClock()
    camera = fake_camera(device, clock)
    camera.open()
    assert camera.read() is not None
    device.plugged = False
    opens_before = device.opens
    # The loss: one immediate reopen in the same read (it fails), then waits of 0.125,
    # 0.25, 0.5, 0.5 s (capped) between attempts; reads in between return None at once.
    attempts_at = []
    for step in range(128):  # 2 s in reads 1/64 s apart
        clock.now = 1.0 + step / 64
        opens = device.opens
        assert camera.read() is None
        if device.opens > opens:
            attempts_at.append(clock.now - 1.0)
    assert attempts_at == [0.0, 0.125, 0.375, 0.875, 1.375, 1.875]
    assert device.opens - opens_before == len(attempts_at)
    stats = camera.stats
    assert stats.dropped_frames == 128
    assert stats.losses == 1
    assert stats.reconnects == 0
    assert not stats.connected
    device.plugged = True
    clock.now = 10.0
    frame = camera.read()
    assert frame is not None
    assert frame.stamp == 10.0
    assert camera.stats.reconnects == 1
    assert camera.stats.connected


def test_a_device_that_reopens_but_gives_no_frame_is_not_spun_on() -> None:
    device = FakeDevice()
    clock = FakeClock()
    camera = fake_camera(device, clock)
    camera.open()
    device.answers = False  # opens fine, never delivers
    for step in range(64):  # 1 s in reads 1/64 s apart
        clock.now = step / 64
        assert camera.read() is None
    # every read would reopen without the backoff; with it: at 0, 0.125, 0.375, 0.875 s
    assert device.opens - 1 == 4
    assert camera.stats.dropped_frames == 64
    assert camera.stats.losses == 5  # the first failed grab, then one after each reopen


# --- the rig -------------------------------------------------------------------------------


def small_rig_config() -> CameraRigParams:
    rig = CameraRigParams()
    small = {"width": WIDTH, "height": HEIGHT, "cx": (WIDTH - 1) / 2, "cy": (HEIGHT - 1) / 2}
    left: CameraParams = replace(rig.left, **small)  # type: ignore[arg-type]
    right: CameraParams = replace(rig.right, **small)  # type: ignore[arg-type]
    return CameraRigParams(left=left, right=right)


def test_the_rig_reads_both_files_as_pairs_in_rig_order(tmp_path: Path) -> None:
    left = write_video(tmp_path / "left.avi", VALUES)
    right = write_video(tmp_path / "right.avi", [255 - v for v in VALUES])
    rig = CameraRig.from_config(small_rig_config(), {"left": str(left), "right": str(right)})
    assert rig.camera_ids == ("left", "right")
    with rig:
        pairs = [rig.read() for _ in range(len(VALUES))]
        after = rig.read()
    for i, pair in enumerate(pairs):
        assert [f.camera_id for f in pair.frames] == ["left", "right"]
        assert level(pair.frames[0]) == pytest.approx(VALUES[i], abs=4)
        assert level(pair.frames[1]) == pytest.approx(255 - VALUES[i], abs=4)
        assert pair.missing == ()
        assert pair.stamp == pair.frames[0].stamp  # left is grabbed first: the older
        assert pair.skew == pair.frames[1].stamp - pair.frames[0].stamp >= 0.0
    assert all(b.stamp > a.stamp for a, b in itertools.pairwise(pairs))
    assert after.frames == ()
    assert after.missing == ("left", "right")
    assert after.stamp == -math.inf
    assert rig.ended
    assert [level(f) for f in rig.latest()] == pytest.approx([VALUES[-1], 255 - VALUES[-1]], abs=4)


class Recording:
    """Wraps the OpenCV opener and logs every grab and retrieve, in call order."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def opener(self, source: CameraSource) -> Capture:
        capture = cv2.VideoCapture(source.path)
        calls = self.calls
        name = Path(source.path).stem

        class Logged:
            def isOpened(self) -> bool:  # noqa: N802 -- OpenCV's name
                return bool(capture.isOpened())

            def grab(self) -> bool:
                calls.append(f"grab {name}")
                return bool(capture.grab())

            def retrieve(self) -> tuple[bool, object]:
                calls.append(f"retrieve {name}")
                ok, image = capture.retrieve()
                return bool(ok), image

            def get(self, prop_id: int, /) -> float:
                return float(capture.get(prop_id))

            def set(self, prop_id: int, value: float, /) -> bool:
                return bool(capture.set(prop_id, value))

            def release(self) -> None:
                capture.release()

        return Logged()


def test_the_rig_grabs_both_cameras_before_decoding_either(tmp_path: Path) -> None:
    left = write_video(tmp_path / "left.avi", VALUES[:2])
    right = write_video(tmp_path / "right.avi", VALUES[:2])
    recording = Recording()
    rig = CameraRig.from_config(
        small_rig_config(),
        {"left": str(left), "right": str(right)},
        opener=recording.opener,
    )
    with rig:
        rig.read()
    assert recording.calls == ["grab left", "grab right", "retrieve left", "retrieve right"]


def test_a_shorter_file_goes_missing_while_the_other_goes_on(tmp_path: Path) -> None:
    left = write_video(tmp_path / "left.avi", VALUES[:3])
    right = write_video(tmp_path / "right.avi", VALUES)
    with CameraRig.from_config(small_rig_config(), {"left": str(left), "right": str(right)}) as rig:
        pairs = [rig.read() for _ in range(5)]
    assert [p.missing for p in pairs] == [(), (), (), ("left",), ("left",)]
    assert [f.camera_id for f in pairs[4].frames] == ["right"]
    assert not rig.ended
    assert rig.stats()["left"].ended
    assert rig.stats()["right"].frames == 5
    assert [f.camera_id for f in rig.latest()] == ["left", "right"]


def test_an_enabled_camera_without_a_source_is_named() -> None:
    with pytest.raises(CameraError, match=r"camera right: no source given \(sources given: left\)"):
        CameraRig.from_config(small_rig_config(), {"left": "0"})


def test_a_disabled_camera_needs_no_source(tmp_path: Path) -> None:
    config = small_rig_config()
    config = replace(config, right=replace(config.right, enabled=False))
    left = write_video(tmp_path / "left.avi", VALUES[:2])
    with CameraRig.from_config(config, {"left": str(left)}) as rig:
        assert rig.camera_ids == ("left",)
        assert [f.camera_id for f in rig.read().frames] == ["left"]


def test_when_one_camera_fails_to_open_the_rig_closes_the_other() -> None:
    device = FakeDevice()
    left = Camera(
        "left", CameraSource.parse("/dev/null"), width=WIDTH, height=HEIGHT, opener=device.opener
    )
    right = Camera("right", CameraSource.parse("/dev/video7-not-here"))
    rig = CameraRig([left, right])
    with pytest.raises(CameraError, match=r"camera right \(/dev/video7-not-here\): cannot open"):
        rig.open()
    assert device.released == 1
    assert not left.stats.connected


def test_a_rig_needs_different_camera_ids(tmp_path: Path) -> None:
    path = tmp_path / "x.avi"
    with pytest.raises(CameraError, match="different camera ids"):
        CameraRig([file_camera(path, "left"), file_camera(path, "left")])


def test_a_frame_of_another_size_mid_run_is_an_error_naming_both_sizes() -> None:
    device = FakeDevice()
    camera = fake_camera(device)
    camera.open()
    assert camera.read() is not None
    device.width, device.height = 32, 24  # another camera on the same port, say
    with pytest.raises(CameraError, match=r"^camera left \(/dev/null\): frames are 32x24, the"):
        camera.read()
