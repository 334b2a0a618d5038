import numpy as np
import pytest

from cpt_ros.images import camera_msgs, header, mask_msg
from cpt_sim.core.camera import CameraParams, camera_info
from cpt_vision.nodes.source_verification_node import rgb_from_msg


def test_camera_msgs_round_trip_the_frame_and_share_the_header(frame_empty):
    img, info = camera_msgs(frame_empty, camera_info(CameraParams()), 12_250_000_000, "cam")
    assert (img.encoding, img.width, img.height, img.step) == ("rgb8", 640, 480, 1920)
    assert img.header == info.header and (img.header.stamp.sec, img.header.stamp.nanosec) == (12, 250_000_000)
    np.testing.assert_array_equal(rgb_from_msg(img), frame_empty.image)
    assert list(info.k) == camera_info(CameraParams())["K"] and len(info.p) == 12
    assert info.distortion_model == "plumb_bob" and (info.width, info.height) == (640, 480)


def test_camera_msgs_refuse_a_size_other_than_the_camera_info(frame_empty):
    with pytest.raises(ValueError):
        camera_msgs(frame_empty.image[:10].copy(), camera_info(CameraParams()), 0)


def test_mask_msg_is_mono8_with_row_step_width():
    m = mask_msg(np.full((4, 6), 255, np.uint8), header(0, "cam"))
    assert (m.encoding, m.width, m.height, m.step, len(m.data)) == ("mono8", 6, 4, 6, 24)
    with pytest.raises(ValueError):
        mask_msg(np.zeros((4, 6, 3), np.uint8), header(0, "cam"))
