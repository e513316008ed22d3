"""Tests of the Python module `recog3d` beside Debian's cv2 (run by ctest: python_module).

The images are opencv-doc's (RECOG3D_TEST_DATA overrides the folder); where they, or cv2,
are missing the tests skip, unless RECOG3D_REQUIRE_TEST_DATA is set (the setup installs both),
and then they fail."""
import glob
import json
import os
import re
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np

import recog3d

DATA = os.environ.get("RECOG3D_TEST_DATA", "/usr/share/doc/opencv-doc/examples/data")
REQUIRED = os.environ.get("RECOG3D_REQUIRE_TEST_DATA", "0") not in ("", "0")
try:
    import cv2
except ImportError:  # Debian's python3-opencv is not installed
    cv2 = None


def needs(*names):
    """Skips (or, where the setup installs them, fails) a test without cv2 or opencv-doc's images."""
    missing = [n for n in names if not os.path.exists(os.path.join(DATA, n))]
    if cv2 is None:
        missing.append("cv2 (python3-opencv)")
    if missing and REQUIRED:
        raise AssertionError(f"missing {missing}, and RECOG3D_REQUIRE_TEST_DATA is set")
    if missing:
        raise unittest.SkipTest(f"missing {missing}")


def grey(name):
    return cv2.imread(os.path.join(DATA, name), cv2.IMREAD_GRAYSCALE)


def box_recognizer():
    rec = recog3d.HoughRecognizer.create()
    rec.addView(grey("box.png"), "box")
    rec.train()
    return rec


def corners(T, w, h):
    """The view's corners mapped into the query by T."""
    p = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float) @ np.asarray(T).T
    return p[:, :2] / p[:, 2:]


def same_detections(a, b):
    return [(d.label, d.view, d.numInliers, d.score, d.transform.tolist(), d.inliers.tolist()) for d in a] == \
           [(d.label, d.view, d.numInliers, d.score, d.transform.tolist(), d.inliers.tolist()) for d in b]


def run_cli(*args):
    """example_recog3d_recognize with `args`; returns its JSON detections of the first query."""
    exe = os.path.join(os.environ.get("RECOG3D_BIN", "build/bin"), "example_recog3d_recognize")
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "d.json")
        subprocess.run([exe, f"--json={out}", *args], check=True, capture_output=True)
        with open(out) as f:
            return json.load(f)["queries"][0]["detections"]


class ModuleTest(unittest.TestCase):
    def setUp(self):
        scratch = tempfile.TemporaryDirectory()  # a folder for the test's files, removed after it
        self.addCleanup(scratch.cleanup)
        self.folder = scratch.name

    def test_readme_example(self):
        # The README's Python example, as written: box found in box_in_scene.png, nothing in aloeL.jpg.
        needs("box.png", "box_in_scene.png", "aloeL.jpg")
        with open(os.environ.get("RECOG3D_README", "README.md")) as f:
            readme = f.read()
        blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
        self.assertEqual(1, len(blocks), "the README has one Python example")
        ns = {}
        cwd = os.getcwd()
        os.chdir(self.folder)
        try:
            exec(blocks[0], ns)
        finally:
            os.chdir(cwd)
        dets, nothing = ns["dets"], ns["nothing"]
        self.assertEqual("box", dets[0].label)
        self.assertEqual([], nothing)
        # Within 1 px of what C++ finds on the same images.
        cpp = run_cli(os.path.join(DATA, "box.png"), os.path.join(DATA, "box_in_scene.png"))
        h, w = grey("box.png").shape
        gap = np.abs(corners(dets[0].transform, w, h) - corners(np.reshape(cpp[0]["transform"], (3, 3)), w, h))
        self.assertLess(gap.max(), 1.0)

    def test_models_cross_between_python_and_cpp(self):
        needs("box.png", "box_in_scene.png")
        scene = os.path.join(DATA, "box_in_scene.png")
        folder = self.folder
        rec = box_recognizer()
        ours = rec.recognize(grey("box_in_scene.png"))
        rec.save(os.path.join(folder, "from_python.yml"))
        cpp = run_cli(f"--model={os.path.join(folder, 'from_python.yml')}", scene)
        self.assertEqual(1, len(cpp))
        self.assertEqual(ours[0].label, cpp[0]["label"])
        np.testing.assert_allclose(ours[0].transform.ravel(), cpp[0]["transform"], rtol=1e-5, atol=1e-5)
        run_cli(f"--save={os.path.join(folder, 'from_cpp.yml')}", os.path.join(DATA, "box.png"), scene)
        back = recog3d.HoughRecognizer.load(os.path.join(folder, "from_cpp.yml"))
        self.assertTrue(same_detections(ours, back.recognize(grey("box_in_scene.png"))))

    def test_keypoints_and_descriptors_from_cv2(self):
        # Features from cv2 (lists of cv2.KeyPoint, numpy descriptors) give what recognize() gives.
        needs("box.png", "box_in_scene.png")
        sift = cv2.SIFT_create()
        rec = recog3d.HoughRecognizer.create()
        view = grey("box.png")
        kps, desc = sift.detectAndCompute(view, None)
        self.assertEqual(0, rec.addViewFeatures(kps, desc, "box", (view.shape[1], view.shape[0])))
        rec.train()
        scene = grey("box_in_scene.png")
        qk, qd = sift.detectAndCompute(scene, None)
        from_features = rec.recognizeFeatures(qk, qd, (scene.shape[1], scene.shape[0]))
        self.assertTrue(same_detections(rec.recognize(scene), from_features))
        # Colour as cv2 reads it (BGR) is converted to grey.
        colour = cv2.imread(os.path.join(DATA, "box_in_scene.png"))
        self.assertTrue(same_detections(from_features, rec.recognize(colour)))
        # Keypoints as an N x 6 array: x, y, size, angle, response, octave.
        arr = np.array([[k.pt[0], k.pt[1], k.size, k.angle, k.response, k.octave] for k in qk], np.float32)
        size = (scene.shape[1], scene.shape[0])
        self.assertTrue(same_detections(from_features, rec.recognizeFeatures(arr, qd, size)))
        d = from_features[0]
        self.assertEqual(d.numInliers, len(d.inliers))
        self.assertEqual((d.numInliers, 3), d.inliers.shape)
        self.assertEqual((3, 3), d.transform.shape)
        self.assertEqual(recog3d.COMBINED_NUM_CLASSIFIERS, len(d.classifierScores))

    def test_bad_input_raises(self):
        needs("box.png")
        rec = recog3d.HoughRecognizer.create()
        with self.assertRaisesRegex(recog3d.error, "train"):
            rec.recognize(np.zeros((64, 64), np.uint8))
        rec = box_recognizer()
        img = grey("box.png")
        with self.assertRaisesRegex(TypeError, "uint8"):
            rec.recognize(img.astype(np.float32))
        with self.assertRaisesRegex(ValueError, "C-contiguous"):
            rec.recognize(img[:, ::2])
        with self.assertRaisesRegex(ValueError, "empty"):
            rec.recognize(np.zeros((0, 0), np.uint8))
        with self.assertRaisesRegex(ValueError, "H x W"):
            rec.recognize(np.zeros((8, 8, 2), np.uint8))
        with self.assertRaisesRegex(TypeError, "numpy array"):
            rec.recognize([[0, 1], [2, 3]])
        with self.assertRaisesRegex(TypeError, "keypoints"):
            rec.recognizeFeatures("not keypoints", np.zeros((1, 128), np.float32), (8, 8))
        with self.assertRaisesRegex(recog3d.error, "one descriptor row per keypoint"):
            rec.recognizeFeatures(np.zeros((3, 2), np.float32), np.zeros((2, 128), np.float32), (8, 8))
        with self.assertRaisesRegex(TypeError, "float32 or uint8"):
            rec.recognizeFeatures(np.zeros((2, 2)), np.zeros((2, 128), np.float64), (8, 8))
        with self.assertRaisesRegex(recog3d.error, "one label per calibration image"):
            rec.calibrate([img], ["box", ""])
        with self.assertRaisesRegex(ValueError, "detector"):
            recog3d.HoughRecognizer.create("SURF")
        with self.assertRaises(recog3d.error):
            recog3d.HoughRecognizer.load(os.path.join(self.folder, "missing.yml"))
        with self.assertRaises(recog3d.error):
            rec.setMethod(7)
        # The recognizer still works after every refusal.
        self.assertEqual("box", rec.recognize(grey("box.png"))[0].label)

    def test_faiss_index_grows_and_forgets(self):
        needs("box.png", "box_in_scene.png", "graf1.png")
        rec = recog3d.HoughRecognizer.create()
        try:
            rec.setIndex("HNSW32")
        except recog3d.error as e:  # a build without FAISS refuses every engine but the default
            self.assertIn("FAISS", str(e))
            self.assertEqual("", rec.getIndex())
            return
        self.assertEqual("HNSW32", rec.getIndex())
        rec.setIndexParameters("efSearch=64")
        rec.addView(grey("graf1.png"), "graf")
        rec.train()
        self.assertEqual("HNSW32", rec.getBuiltIndex())
        self.assertEqual([], [d.label for d in rec.recognize(grey("box_in_scene.png"))])
        rec.addView(grey("box.png"), "box")  # no train(): the index grows
        self.assertEqual("box", rec.recognize(grey("box_in_scene.png"))[0].label)
        path = os.path.join(self.folder, "m.yml.gz")
        rec.save(path)
        self.assertEqual(1, len(glob.glob(path + ".*.data")))  # the views and the index, beside the model
        back = recog3d.HoughRecognizer.load(path)
        self.assertEqual("HNSW32", back.getIndex())
        self.assertEqual("efSearch=64", back.getIndexParameters())
        self.assertEqual("box", back.recognize(grey("box_in_scene.png"))[0].label)
        self.assertEqual(1, back.removeLabel("box"))
        self.assertEqual([], [d.label for d in back.recognize(grey("box_in_scene.png"))])

    def test_index_trained_apart(self):
        needs("box.png", "box_in_scene.png", "graf1.png")
        rec = recog3d.HoughRecognizer.create()
        try:
            rec.setIndex("IVF16,Flat")
        except recog3d.error:  # a build without FAISS: test_faiss_index_grows_and_forgets checks the refusal
            return
        rec.setIndexParameters("nprobe=16")
        sample = np.random.default_rng(5).uniform(0, 100, (2000, 128)).astype(np.float32)
        rec.trainIndex(sample)
        self.assertTrue(rec.isIndexTrainedApart())
        rec.train()  # no views: an empty index that grows
        rec.addView(grey("graf1.png"), "graf")
        rec.addView(grey("box.png"), "box")
        self.assertEqual("IVF16,Flat", rec.getBuiltIndex())
        self.assertEqual("box", rec.recognize(grey("box_in_scene.png"))[0].label)
        with self.assertRaises(recog3d.error):
            rec.trainIndex(np.ascontiguousarray(sample[:, :64]))
        path = os.path.join(self.folder, "m.yml")
        rec.save(path)
        mapped = recog3d.HoughRecognizer.load(path, map_index=True)  # the inverted file's lists mapped
        self.assertTrue(mapped.isIndexMapped())
        self.assertFalse(recog3d.HoughRecognizer.load(path).isIndexMapped())
        self.assertEqual("box", mapped.recognize(grey("box_in_scene.png"))[0].label)

    def test_labels_per_keypoint(self):
        needs("box.png", "box_in_scene.png")
        rec = box_recognizer()
        self.assertEqual(1, rec.getLabelsPerKeypoint())
        with self.assertRaises(recog3d.error):
            rec.setLabelsPerKeypoint(0)
        rec.setLabelsPerKeypoint(8)
        self.assertEqual("box", rec.recognize(grey("box_in_scene.png"))[0].label)
        path = os.path.join(self.folder, "m.yml")
        rec.save(path)
        self.assertEqual(8, recog3d.HoughRecognizer.load(path).getLabelsPerKeypoint())

    def test_four_threads_give_the_serial_detections(self):
        needs("box.png", "box_in_scene.png", "graf1.png")
        rec = box_recognizer()
        images = [grey("box_in_scene.png"), grey("graf1.png"), grey("box.png")] * 4
        serial = [rec.recognize(im) for im in images]
        results = [None] * len(images)

        def work(k):
            for i in range(k, len(images), 4):
                results[i] = rec.recognize(images[i])

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for s, r in zip(serial, results):
            self.assertTrue(same_detections(s, r))

    def test_recognize_releases_the_gil(self):
        # While one thread is inside recognize(), another runs Python: with the GIL held it could
        # not run at all in the middle of the call.
        needs("box.png", "box_in_scene.png")
        rec = box_recognizer()
        scene = grey("box_in_scene.png")
        span = []

        def work():
            t0 = time.perf_counter()
            rec.recognize(scene)
            span.extend([t0, time.perf_counter()])

        worker = threading.Thread(target=work)
        samples = []
        worker.start()
        while worker.is_alive():
            samples.append(time.perf_counter())
        worker.join()
        t0, t1 = span
        middle = [s for s in samples if t0 + 0.25 * (t1 - t0) < s < t0 + 0.75 * (t1 - t0)]
        self.assertGreater(len(middle), 10, f"the main thread ran {len(middle)} times mid-call ({t1 - t0:.3f} s)")

    def test_calibration_and_rates(self):
        needs("box.png", "box_in_scene.png")
        rec = box_recognizer()
        scene = grey("box_in_scene.png")
        op = rec.calibrate([scene, np.full(scene.shape, 128, np.uint8)], ["box", ""], 1.0)
        self.assertEqual((0.0, 1.0), (op.fpr, op.tpr))
        d = rec.recognize(scene)[0]
        self.assertEqual(1.0, d.probability)
        self.assertEqual(recog3d.COMBINED_TIERED, rec.getOperatingClassifier())
        r = recog3d.recognitionRates(["box", "", "toy"], ["box", "", "box"])
        self.assertEqual((0.5, 0.0, 0.5), (r.tpr, r.fpr, r.wrongLabelRate))
        hull = recog3d.RocConvexHull.create()
        hull.addPoint("extension", 0.0, 0.52)
        hull.addPoint("lowe", 0.09, 0.74)
        self.assertEqual(["extension", "lowe", "always"], [p.classifier for p in hull.hull()])
        self.assertEqual("extension", hull.optimalPoint(6.0).first.classifier)

    def test_verifiers_on_their_own(self):
        # Users with their own features and matches: H1 of the box from cv2's matches, then the
        # two-plane check of a homography against itself (no 3D evidence: the same plane).
        needs("box.png", "box_in_scene.png")
        sift = cv2.SIFT_create()
        vk, vd = sift.detectAndCompute(grey("box.png"), None)
        qk, qd = sift.detectAndCompute(grey("box_in_scene.png"), None)
        pairs = cv2.BFMatcher().knnMatch(qd, vd, k=2)
        matches = [m for m, n in pairs if m.distance < 0.8 * n.distance]
        ver = recog3d.HomographyHoughVerifier.create()
        result = ver.verify(qk, vk, matches, list(range(len(matches))))
        self.assertNotEqual(recog3d.VERIFY_REJECT, result.decision)
        self.assertGreater(result.numInliers, 30)
        as_array = ver.verify(qk, vk, np.array([[m.queryIdx, m.trainIdx] for m in matches]), list(range(len(matches))))
        np.testing.assert_array_equal(result.transform, as_array.transform)
        two = recog3d.TwoPlaneEpipolarConsistency.create()
        # The box's front is one plane: the second-plane search finds no consistent pair.
        scene_size = (grey("box_in_scene.png").shape[1], grey("box_in_scene.png").shape[0])
        view_size = (grey("box.png").shape[1], grey("box.png").shape[0])
        search = two.verify(qk, vk, matches, result, [], ver, view_size, scene_size)
        self.assertNotEqual(recog3d.TWO_PLANE_CONSISTENT, search.decision)
        same = two.evaluate(result.transform, result.transform)
        self.assertEqual(recog3d.TWO_PLANE_NO_3D_EVIDENCE, same.decision)
        self.assertEqual(0.03, two.getMaxError())
        with self.assertRaisesRegex(ValueError, "3 x 3"):
            two.evaluate(np.eye(2), result.transform)


if __name__ == "__main__":
    unittest.main()
