// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_HPP
#define OPENCV_RECOG3D_HPP

#include "opencv2/recog3d/view_database.hpp"
#include "opencv2/recog3d/similarity_hough.hpp"
#include "opencv2/recog3d/verification.hpp"
#include "opencv2/recog3d/affine_hough_verifier.hpp"
#include "opencv2/recog3d/homography_hough_verifier.hpp"
#include "opencv2/recog3d/two_plane_epipolar_consistency.hpp"
#include "opencv2/recog3d/roc_convex_hull.hpp"
#include "opencv2/recog3d/hough_recognizer.hpp"

/**
@defgroup recog3d Object and scene recognition with 3D constraints

Lowe's SIFT recognition @cite Lowe04 (kNN matching, ratio test, Hough voting over
similarity transforms, iterative affine least squares), extended as in
@cite Recog3D : a homography fit seeded by each Hough bin, a 3D self-consistency
check from two homographies found in different Hough bins, the epipolar
geometry and relative pose that follow from them, and the combination of the
classifiers one pass computes (Lowe's lenient verdict, H1's inliers and acceptance,
the strict 3D verdict) by the ROC convex hull @cite Provost01, with a calibrated
probability per detection.

The stages are separate classes that work on plain OpenCV types, so each can sit
behind any cv::Feature2D and cv::DescriptorMatcher:

| stage | class |
|---|---|
| training views, kNN matching, other-label ratio test | cv::ViewDatabase |
| 4D Hough voting over similarities | cv::SimilarityHough |
| Lowe's affine verification | cv::AffineHoughVerifier |
| homography verification (paper 3.2.1) | cv::HomographyHoughVerifier |
| two-plane 3D consistency and pose (paper 3.2.2) | cv::TwoPlaneEpipolarConsistency |
| classifier combination (paper 3.3) | cv::RocConvexHull |
| the composed recognizer (default RECOG3D_COMBINED: both classifiers, one decision, paper 3.3) | cv::HoughRecognizer |

Conventions: keypoint coordinates follow OpenCV (pixel centre at integer
coordinates); every transform maps training-view coordinates to query
coordinates, `x_query ~ T * x_train`.
*/

#endif
