#!/usr/bin/python3
"""Distractor views for scale runs: seeded random crops, 200-400 px a side, of real images that
are not the queries of the set being measured. Writes the crops and views.csv (image,label) for
example_recog3d_evaluate --distractors.

  /usr/bin/python3 scripts/make_distractors.py --data=../shared/data --set=grocery-dev --count=1000 --out=DIR

Sources: distractors/coco256, plus, for grocery-dev, the geometry sets and scenes3d-dev; for
scenes3d-dev, grocery-dev; for any other set, every other recognition set. No image with the
content of one of the measured set's images is used.
"""
import argparse
import glob
import hashlib
import os
import random

import cv2

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".ppm", ".pgm", ".bmp")


def images_under(folder):
    return sorted(p for p in glob.glob(os.path.join(folder, "**", "*"), recursive=True)
                  if p.lower().endswith(IMAGE_EXTENSIONS))


def digest(path):
    with open(path, "rb") as f:
        return hashlib.md5(f.read()).hexdigest()


def sources(data, measured):
    recognition = os.path.join(data, "recognition")
    folders = [os.path.join(data, "distractors", "coco256")]
    if measured == "grocery-dev":
        folders += sorted(glob.glob(os.path.join(data, "geometry", "*")))
        folders.append(os.path.join(recognition, "scenes3d-dev"))
    elif measured == "scenes3d-dev":
        folders.append(os.path.join(recognition, "grocery-dev"))
    else:
        folders += [f for f in sorted(glob.glob(os.path.join(recognition, "*"))) if os.path.basename(f) != measured]
    # The measured set's images, by content: sets share files (scenes3d-dev's negatives are
    # grocery-dev's, its fountain frames strecha-dev's).
    own = {digest(p) for p in images_under(os.path.join(recognition, measured))}
    paths = [p for f in folders for p in images_under(f) if digest(p) not in own]
    if not paths:
        raise SystemExit(f"no source images for {measured} under {data}")
    return paths


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", required=True, help="the shared data folder")
    parser.add_argument("--set", required=True, help="the recognition set being measured (its images are excluded)")
    parser.add_argument("--count", type=int, required=True, help="how many crops")
    parser.add_argument("--out", required=True, help="output folder (created): the crops and views.csv")
    parser.add_argument("--seed", type=int, default=1, help="seed of the crops")
    args = parser.parse_args()
    paths = sources(args.data, args.set)
    rng = random.Random(args.seed)
    os.makedirs(args.out, exist_ok=True)
    cache = {}
    rows = []
    while len(rows) < args.count:
        path = paths[rng.randrange(len(paths))]
        if path not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[path] = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        image = cache[path]
        w, h = rng.randint(200, 400), rng.randint(200, 400)
        if image is None or image.shape[1] < w or image.shape[0] < h:
            continue
        x, y = rng.randint(0, image.shape[1] - w), rng.randint(0, image.shape[0] - h)
        name = f"d{len(rows):06d}.jpg"
        if not cv2.imwrite(os.path.join(args.out, name), image[y:y + h, x:x + w], [cv2.IMWRITE_JPEG_QUALITY, 90]):
            raise SystemExit(f"cannot write {name} in {args.out}")
        rows.append(f"{name},distractor_{len(rows):06d}")
    with open(os.path.join(args.out, "views.csv"), "w") as f:
        f.write("image,label\n" + "\n".join(rows) + "\n")
    print(f"wrote {len(rows)} crops of {len(paths)} source images to {args.out}/views.csv")


if __name__ == "__main__":
    main()
