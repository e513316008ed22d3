#!/usr/bin/env python
# This file is part of the recog3d module. It is subject to the license terms
# in the LICENSE file found in the top-level directory of this distribution.
#
# Python tests of recog3d, in the style of OpenCV's own (modules/python/test):
# run by OpenCV's modules/python/test/test.py, which finds misc/python/test of
# every wrapped module. The images are those of Debian's opencv-doc package
# (or OPENCV_TEST_DATA_PATH / RECOG3D_TEST_DATA).
from __future__ import print_function

import os
import sys
import tempfile

import numpy as np
import cv2 as cv

from tests_common import NewOpenCVTests

DOC_DATA = '/usr/share/doc/opencv-doc/examples/data'


def data_path(name):
    for root in (os.environ.get('RECOG3D_TEST_DATA'), DOC_DATA):
        if root and os.path.isfile(os.path.join(root, name)):
            return os.path.join(root, name)
    return None


def project(H, pts):
    q = cv.perspectiveTransform(np.asarray(pts, np.float64).reshape(-1, 1, 2), np.asarray(H))
    return q.reshape(-1, 2)


def textured(size, seed):
    """A seeded, blurred noise image: texture SIFT finds many keypoints on."""
    rng = np.random.RandomState(seed)
    img = rng.randint(0, 256, (size[1], size[0])).astype(np.uint8)
    img = cv.GaussianBlur(img, (0, 0), 2.0)
    return cv.normalize(img, None, 0, 255, cv.NORM_MINMAX)


def look_at(azimuth_deg):
    """World->camera (R, t) of a camera 4.5 units from the origin, looking at it."""
    az = np.radians(azimuth_deg)
    C = np.array([4.5 * np.sin(az), -1.2, -4.5 * np.cos(az)])
    z = -C / np.linalg.norm(C)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.array([x, y, z])
    return R, -R.dot(C)


def render_box(K, azimuth_deg, faces, background_seed):
    """Two textured faces of the cube [-1,1]^3 (z = -1 and x = -1) over a textured background."""
    size = (640, 480)
    img = textured(size, background_seed)
    R, t = look_at(azimuth_deg)
    origins = [np.array([-1.0, -1, -1]), np.array([-1.0, -1, 1])]
    us = [np.array([2.0, 0, 0]), np.array([0.0, 0, -2])]
    vs = [np.array([0.0, 2, 0]), np.array([0.0, 2, 0])]
    for tex, o, u, v in zip(faces, origins, us, vs):
        su = R.dot(u) / (tex.shape[1] - 1)
        sv = R.dot(v) / (tex.shape[0] - 1)
        oc = R.dot(o) + t
        P = K.dot(np.column_stack([su, sv, oc]))
        warped = cv.warpPerspective(tex, P, size, flags=cv.INTER_LINEAR)
        mask = cv.warpPerspective(np.full(tex.shape, 255, np.uint8), P, size, flags=cv.INTER_NEAREST)
        mask = cv.erode(mask, None)
        img[mask > 0] = warped[mask > 0]
    return img, R, t


def rotation_error_deg(Ra, Rb):
    rvec, _ = cv.Rodrigues(np.asarray(Ra).dot(np.asarray(Rb).T))
    return np.degrees(np.linalg.norm(rvec))


class recog3d_test(NewOpenCVTests):

    def load_gray(self, name):
        path = data_path(name)
        if path is None:
            if os.environ.get('RECOG3D_REQUIRE_TEST_DATA', '0') not in ('', '0'):
                self.fail('%s not found, and RECOG3D_REQUIRE_TEST_DATA is set (the setup installs it)' % name)
            self.skipTest('%s not found (install opencv-doc or set RECOG3D_TEST_DATA)' % name)
        img = cv.imread(path, cv.IMREAD_GRAYSCALE)
        self.assertIsNotNone(img, path)
        return img

    def test_box_in_scene(self):
        box = self.load_gray('box.png')
        scene = self.load_gray('box_in_scene.png')
        rec = cv.HoughRecognizer.create()
        rec.setMethod(cv.RECOG3D_HOMOGRAPHY)
        self.assertEqual(0, rec.addView(box, 'box'))
        rec.train()
        detections = rec.recognize(scene)
        self.assertGreaterEqual(len(detections), 1)
        d = detections[0]
        self.assertEqual('box', d.label)
        self.assertEqual(0, d.view)
        self.assertEqual(cv.RECOG3D_HOMOGRAPHY, d.method)
        self.assertEqual(cv.VERIFY_ACCEPT, d.decision)
        H = np.asarray(d.transform)
        self.assertEqual((3, 3), H.shape)
        self.assertEqual(d.numInliers, len(d.inliers))
        self.assertGreaterEqual(d.numInliers, 40)
        self.assertTrue(0.0 < d.inlierFraction <= 1.0)

        # H maps every inlier of the training view onto its query keypoint (the
        # verifier's tolerance), and the box lands inside the scene.
        db = rec.getDatabase()
        kq, _ = db.detectAndCompute(scene)
        kt = db.getViewKeypoints(0)
        p1 = np.array([kt[m.trainIdx].pt for m in d.inliers])
        p2 = np.array([kq[m.queryIdx].pt for m in d.inliers])
        err = np.linalg.norm(project(H, p1) - p2, axis=1)
        self.assertLess(np.median(err), 2.0)
        h, w = box.shape
        corners = project(H, [[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]])
        self.assertTrue(np.all(corners > -20))
        self.assertTrue(np.all(corners[:, 0] < scene.shape[1] + 20))
        self.assertTrue(np.all(corners[:, 1] < scene.shape[0] + 20))

    def test_box_warped_into_clutter(self):
        """box.png warped by a known homography into clutter: the detection's H puts the
        box's corners within 2 px of the truth."""
        box = self.load_gray('box.png')
        truth = np.array([[0.9, 0.15, 120], [-0.1, 0.85, 90], [4e-4, 2e-4, 1]])
        size = (640, 480)
        scene = textured(size, 52)
        warped = cv.warpPerspective(box, truth, size, flags=cv.INTER_LINEAR)
        mask = cv.erode(cv.warpPerspective(np.full(box.shape, 255, np.uint8), truth, size,
                                           flags=cv.INTER_NEAREST), None)
        scene[mask > 0] = warped[mask > 0]
        h, w = box.shape
        corners = [[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]]
        for method in (cv.RECOG3D_HOMOGRAPHY, cv.RECOG3D_COMBINED):
            rec = cv.HoughRecognizer.create()
            rec.setMethod(method)
            rec.addView(box, 'box')
            rec.train()
            detections = rec.recognize(scene)
            self.assertEqual(1, len(detections), method)
            self.assertEqual('box', detections[0].label)
            err = np.linalg.norm(project(detections[0].transform, corners) - project(truth, corners), axis=1)
            self.assertLess(np.max(err), 2.0, method)

    def test_rendered_box_3d_pose(self):
        K = np.array([[700.0, 0, 319.5], [0, 700, 239.5], [0, 0, 1]])
        faces = [textured((400, 400), 21), textured((400, 400), 22)]
        view, Rv, tv = render_box(K, -45, faces, 30)
        query, Rq, tq = render_box(K, -30, faces, 31)
        R_true = Rq.dot(Rv.T)
        t_true = tq - R_true.dot(tv)

        rec = cv.HoughRecognizer.create()
        rec.setMethod(cv.RECOG3D_HOMOGRAPHY_3D)
        rec.getHomographyVerifier().setAcceptFraction(0.95)  # one face is not enough: the 3D check decides
        rec.addView(view, 'box')
        rec.train()
        rec.setIntrinsics(K)
        detections = rec.recognize(query)
        self.assertGreaterEqual(len(detections), 1)
        d = detections[0]
        self.assertTrue(d.has3D)
        g = d.geometry
        self.assertEqual(cv.TWO_PLANE_CONSISTENT, g.decision)
        self.assertLess(g.consistencyError, rec.getTwoPlane().getMaxError())
        self.assertGreater(len(g.inliers2), 10)
        self.assertTrue(g.hasPose)
        # Measured: 1346 + 52 inliers, rotation error 0.043 deg, translation direction 0.11 deg.
        self.assertLess(rotation_error_deg(g.R, R_true), 0.5)
        t = np.asarray(g.t).ravel()
        cos_t = t.dot(t_true) / (np.linalg.norm(t) * np.linalg.norm(t_true))
        self.assertLess(np.degrees(np.arccos(min(1.0, cos_t))), 2.0)
        # F is the epipolar geometry of the pair: the epipoles are its null vectors.
        F = np.asarray(g.F)
        self.assertLess(np.linalg.norm(F.dot(np.asarray(g.epipole1).ravel())), 1e-6)
        self.assertLess(np.linalg.norm(F.T.dot(np.asarray(g.epipole2).ravel())), 1e-6)
        # With the second-plane search off, the 3D check is gone: H1 alone is not accepted here.
        rec.getTwoPlane().setSecondPlaneSearch(False)
        self.assertEqual(0, len(rec.recognize(query)))
        with self.assertRaises(cv.error):
            rec.getTwoPlane().setMaxSecondClusters(-1)

    def test_two_plane_evaluate_exact(self):
        # Homographies of two planes under one motion are consistent (Eq. 7 ~ 0);
        # a homography from another motion is not.
        K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
        R, _ = cv.Rodrigues(np.array([0.05, -0.3, 0.02]))
        t = np.array([0.4, 0.05, 0.1])

        def plane_h(R, t, n, d):
            H = K.dot(R + np.outer(t, n) / d).dot(np.linalg.inv(K))
            return H / H[2, 2]

        H1 = plane_h(R, t, np.array([0.0, 0, 1]), 5.0)
        H2 = plane_h(R, t, np.array([0.8, 0, 0.6]), 4.0)
        tpc = cv.TwoPlaneEpipolarConsistency.create()
        good = tpc.evaluate(H1, H2)
        self.assertEqual(cv.TWO_PLANE_CONSISTENT, good.decision)
        self.assertLess(good.consistencyError, 1e-6)
        R_other, _ = cv.Rodrigues(np.array([0.3, 0.2, -0.1]))
        bad = tpc.evaluate(H1, plane_h(R_other, np.array([-0.3, 0.2, 0.05]), np.array([0.8, 0, 0.6]), 4.0))
        self.assertEqual(cv.TWO_PLANE_INCONSISTENT, bad.decision)
        self.assertGreater(bad.consistencyError, tpc.getMaxError())

    def test_verifier_on_plain_matches(self):
        # The verifier alone, behind a user's own matching, seeded by a similarity.
        rng = np.random.RandomState(5)
        H_true = np.array([[0.9, 0.15, 30.0], [-0.1, 1.05, 12.0], [2e-4, 1e-4, 1.0]])
        p1 = rng.uniform(0, 400, (120, 2))
        p2 = project(H_true, p1) + rng.normal(0, 0.5, (120, 2))
        p2[100:] = rng.uniform(0, 400, (20, 2))  # 20 outliers
        kp1 = [cv.KeyPoint(float(x), float(y), 4.0) for x, y in p1]
        kp2 = [cv.KeyPoint(float(x), float(y), 4.0) for x, y in p2]
        matches = [cv.DMatch(i, i, 0.0) for i in range(len(p1))]
        ver = cv.HomographyHoughVerifier.create()
        seed = np.array([[H_true[0, 0], H_true[0, 1], H_true[0, 2]],
                         [H_true[1, 0], H_true[1, 1], H_true[1, 2]], [0, 0, 1]])
        res = ver.verify(kp2, kp1, matches, list(range(30)), seed, (400, 400), (400, 400))
        self.assertNotEqual(cv.VERIFY_REJECT, res.decision)
        inl = set(res.inliers)
        self.assertGreaterEqual(len(inl & set(range(100))), 95)
        self.assertLessEqual(len(inl - set(range(100))), 1)
        corners = [[0, 0], [399, 0], [399, 399], [0, 399]]
        self.assertLess(np.max(np.linalg.norm(project(res.transform, corners) - project(H_true, corners), axis=1)), 2.0)

    def test_roc_convex_hull(self):
        # The paper's SLAM ROC points (section 4.1.2): slopes 2.4 and 1.2 along the hull.
        h = cv.RocConvexHull.create()
        h.addCurve('extension', [0.0, 0.09], [0.52, 0.74], [2.0, 1.0])
        h.addCurve('lowe', [0.0, 0.20, 0.30], [0.19, 0.87, 0.88], [30.0, 10.0, 5.0])
        hull = h.hull()
        self.assertEqual(['extension', 'extension', 'lowe'], [p.classifier for p in hull[:3]])
        self.assertAlmostEqual(22.0 / 9.0, (hull[1].tpr - hull[0].tpr) / (hull[1].fpr - hull[0].fpr))
        self.assertAlmostEqual(2.4, cv.RocConvexHull.isoPerformanceSlope(1.2, 1.0, 2.0, 1.0))
        self.assertEqual('lowe', h.optimalPoint(1.0).first.classifier)
        op = h.pointAtFpr(0.15)
        self.assertAlmostEqual(5.0 / 11.0, op.weightFirst)
        self.assertEqual('extension', cv.RocConvexHull.choose(op, 0.2).classifier)
        self.assertEqual('lowe', cv.RocConvexHull.choose(op, 0.8).classifier)
        with self.assertRaises(cv.error):
            cv.RocConvexHull.choose(op, 1.5)

    def test_combined_calibration(self):
        # RECOG3D_COMBINED is the default; its operating threshold is calibrated from labelled
        # candidates (one per image, cv.Detection() for none) and stored with the model.
        box = self.load_gray('box.png')
        scene = self.load_gray('box_in_scene.png')
        rec = cv.HoughRecognizer.create()
        self.assertEqual(cv.RECOG3D_COMBINED, rec.getMethod())
        rec.addView(box, 'box')
        rec.train()
        rec.setOperatingThreshold(-sys.float_info.max)
        d = rec.recognize(scene)[0]
        self.assertEqual('box', d.label)
        self.assertTrue(d.support & cv.DETECTION_LENIENT)
        self.assertGreater(d.lenientScore, 2.0)
        none = cv.Detection()
        self.assertEqual(-1, none.view)
        op = rec.calibrateDetections([d, none], ['box', ''], 1.0)
        self.assertEqual(1.0, op.tpr)
        self.assertEqual(0.0, op.fpr)
        threshold = rec.getOperatingThreshold()
        self.assertEqual(d.score, threshold)  # no report below the box's: its own score
        path = os.path.join(tempfile.mkdtemp(), 'model.yml')
        rec.save(path)
        back = cv.HoughRecognizer.load(path)
        self.assertEqual(threshold, back.getOperatingThreshold())
        self.assertEqual(d.score, back.recognize(scene)[0].score)
        with self.assertRaises(cv.error):
            rec.calibrateDetections([d], ['box', ''], 1.0)

    def test_calibrated_classifier_and_rates(self):
        # One definition of the rates, in the library: TPR and wrong labels over positives, FPR over negatives.
        r = cv.recognitionRates(['box', '', 'toy', 'box'], ['box', '', 'box', ''])
        self.assertEqual((2, 2), (r.positives, r.negatives))
        self.assertEqual(0.5, r.tpr)
        self.assertEqual(0.5, r.fpr)
        self.assertEqual(0.5, r.wrongLabelRate)
        curve = cv.recognitionRoc(['box', '', 'toy', 'box'], [3.0, 0.0, 2.0, 1.0], ['box', '', 'box', ''])
        self.assertEqual([3.0, 2.0, 1.0], [p.threshold for p in curve])
        self.assertEqual([0.0, 0.0, 0.5], [p.fpr for p in curve])
        # Every candidate carries each CombinedClassifier's score; a calibration picks one and fits
        # the probability of a right label, which recognize() then reports.
        box = self.load_gray('box.png')
        scene = self.load_gray('box_in_scene.png')
        rec = cv.HoughRecognizer.create()
        rec.addView(box, 'box')
        rec.train()
        d = rec.recognize(scene)[0]
        self.assertEqual(cv.COMBINED_NUM_CLASSIFIERS, len(d.classifierScores))
        self.assertEqual(d.numInliers, d.classifierScores[cv.COMBINED_H1_INLIERS])
        self.assertEqual(-1.0, d.probability)
        self.assertEqual(cv.COMBINED_TIERED, rec.getOperatingClassifier())
        rec.calibrateDetections([d, cv.Detection()], ['box', ''], 1.0)
        found = rec.recognize(scene)[0]
        self.assertEqual(1.0, found.probability)  # the one report seen was right
        rec.setOperatingClassifier(cv.COMBINED_H1_INLIERS)
        self.assertEqual(-1.0, rec.recognize(scene)[0].probability)  # another classifier: uncalibrated
        applied = rec.applyOperatingPoint([d])
        self.assertEqual(d.numInliers, applied[0].score)
        with self.assertRaises(cv.error):
            rec.setOperatingClassifier(cv.COMBINED_NUM_CLASSIFIERS)
        with self.assertRaises(cv.error):
            cv.recognitionRates(['box'], ['box', ''])

    def box_and_noise(self):
        """A recognizer trained on box.png and a view of blurred noise, and box_in_scene.png."""
        rec = cv.HoughRecognizer.create()
        rec.addView(self.load_gray('box.png'), 'box')
        rec.addView(cv.GaussianBlur(np.random.RandomState(7).randint(0, 256, (180, 240)).astype(np.uint8),
                                    (0, 0), 1.5), 'noise')
        rec.train()
        return rec, self.load_gray('box_in_scene.png')

    def test_ambiguity_ratio(self):
        # The object-level ratio test: off by default, stored with the model, checked, and it
        # drops no detection that another label does not contest.
        rec, scene = self.box_and_noise()
        self.assertEqual(0.0, rec.getAmbiguityRatio())
        expected = rec.recognize(scene)[0]
        rec.setAmbiguityRatio(0.8)
        d = rec.recognize(scene)[0]
        self.assertEqual('box', d.label)
        self.assertEqual(expected.numInliers, d.numInliers)
        with self.assertRaises(cv.error):
            rec.setAmbiguityRatio(1.5)
        self.assertEqual(0.8, rec.getAmbiguityRatio())
        path = os.path.join(tempfile.mkdtemp(), 'model.yml')
        rec.save(path)
        self.assertEqual(0.8, cv.HoughRecognizer.load(path).getAmbiguityRatio())

    def test_distinctiveness(self):
        # The training-side ratio test: off by default, checked, stored with the model, and a
        # database trained with it still finds the box, on no more inliers than without it.
        rec, scene = self.box_and_noise()
        db = rec.getDatabase()
        self.assertEqual(0.0, db.getDistinctiveness())
        expected = rec.recognize(scene)[0]
        db.setDistinctiveness(0.8)
        with self.assertRaises(cv.error):
            db.setDistinctiveness(1.5)
        self.assertEqual(0.8, db.getDistinctiveness())
        rec.train()
        d = rec.recognize(scene)[0]
        self.assertEqual('box', d.label)
        self.assertLessEqual(d.numInliers, expected.numInliers)
        self.assertGreater(d.numInliers, 0.5 * expected.numInliers)
        path = os.path.join(tempfile.mkdtemp(), 'model.yml')
        rec.save(path)
        self.assertEqual(0.8, cv.HoughRecognizer.load(path).getDatabase().getDistinctiveness())

    def test_corrupt_model_raises(self):
        with self.assertRaises(cv.error):
            cv.HoughRecognizer.loadFromString('%YAML:1.0\n---\nrecognizer:\n   views: [ 1, 2')


if __name__ == '__main__':
    NewOpenCVTests.bootstrap()
