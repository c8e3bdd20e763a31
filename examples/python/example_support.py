"""What the examples share: progress on stderr, atomic CSV and text outputs, and the segmentation config
read from either kind of config file. Imported from the examples' own folder."""
import csv
import os
import sys
import time

import segmap


def progress(what, done, total, t0, every=10):
    """A progress line (rate and ETA) on stderr every `every` scans and at the end."""
    if done == total or done % every == 0:
        rate = done / max(time.time() - t0, 1e-9)
        eta = (total - done) / rate if rate > 0 else float("inf")
        print(f"\r{what}: {done}/{total} scans, {rate:.1f}/s, ETA {eta:.0f} s", end="\n" if done == total else "",
              file=sys.stderr, flush=True)


def fmt(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6f}"
    return str(v)


def write_csv(path, header, rows):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([fmt(v) for v in r])
    os.replace(tmp, path)


def write_atomic(path, text):
    with open(path + ".tmp", "w") as fh:
        fh.write(text)
    os.replace(path + ".tmp", path)


def load_segmentation_config(path, overrides):
    """A segmentation config file, or the segmentation section of a segmap-localize config file."""
    if path and not os.path.isfile(path):
        raise segmap.InputError(f"{path}: config file not found")
    try:
        return segmap.SegmentationConfig.from_yaml(path, overrides)
    except segmap.ConfigError as as_segmentation:
        try:
            cfg = segmap.LocalizeConfig.from_yaml(path, ["segmentation." + o for o in overrides])
        except segmap.ConfigError as as_localize:
            raise segmap.ConfigError(f"neither a segmentation config ({as_segmentation}) nor a segmap-localize "
                                     f"config ({as_localize})") from None
        return segmap.SegmentationConfig(cfg.system["segmentation"])
