import json

import cv2
import numpy as np

from cpt_bringup.cli.main import main


def test_cpt_verify_image_json_reports_the_verdict(tmp_path, capsys, frame_with_source):
    png = tmp_path / "frame.png"
    cv2.imwrite(str(png), cv2.cvtColor(frame_with_source.image, cv2.COLOR_RGB2BGR))
    mask = tmp_path / "mask.png"
    assert main(["verify", str(png), "--json", "--mask", str(mask)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verified"] is True
    assert 0.0 <= out["confidence"] <= 1.0 and 0.0 < out["matched_fraction"] < 1.0
    m = cv2.imread(str(mask), cv2.IMREAD_GRAYSCALE)
    assert m.shape == frame_with_source.image.shape[:2] and set(np.unique(m)) <= {0, 255}


def test_cpt_verify_missing_or_unreadable_image_is_one_line_error(tmp_path, capsys):
    assert main(["verify", str(tmp_path / "nope.png")]) == 2
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png")
    assert main(["verify", str(junk)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("cpt verify: error:") for line in err)


def test_cpt_verify_bad_pattern_is_a_user_error(tmp_path, capsys, frame_empty):
    png = tmp_path / "f.png"
    cv2.imwrite(str(png), frame_empty.image)
    assert main(["verify", str(png), "--pattern", "300,0,0"]) == 2


def test_cpt_verify_bag_verifies_each_image_and_warns_on_a_bad_one(tmp_path, capsys, frame_with_source, frame_empty):
    from sensor_msgs.msg import Image

    from cpt_bag.writer import BagWriter

    def msg(rgb, encoding="rgb8"):
        h, w, _ = rgb.shape
        return Image(height=h, width=w, encoding=encoding, step=3 * w, data=rgb.tobytes())

    bag = tmp_path / "cam.mcap"
    with BagWriter(bag) as wr:
        wr.write_message("/camera/image_raw", msg(frame_with_source.image), 1_000_000_000)
        wr.write_message("/camera/image_raw", msg(frame_empty.image[..., ::-1].copy(), "bgr8"), 2_000_000_000)
        wr.write_message("/camera/image_raw", msg(frame_empty.image, "32FC1"), 3_000_000_000)
    assert main(["verify", str(bag), "--json"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x.get("verified") for x in lines[:2]] == [True, False]
    assert "unsupported image encoding" in lines[2]["warning"]


def test_cpt_verify_unreadable_bag_is_a_user_error(tmp_path, capsys):
    bag = tmp_path / "x.mcap"
    bag.write_bytes(b"not a bag")
    assert main(["verify", str(bag)]) == 2
    assert "MCAP" in capsys.readouterr().err


def test_cpt_verify_eval_json_has_the_fixed_keys(capsys):
    assert main(["verify", "--eval", "--n", "6", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("accuracy", "iou", "precision", "recall", "baseline_accuracy", "baseline_iou", "n"):
        assert k in out
    assert out["n"] == 6
