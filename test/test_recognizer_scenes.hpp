// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Scenes, renderings and comparisons shared by the recognizer's tests (test_hough_recognizer.cpp
// and test_recognizer_*.cpp).
#ifndef OPENCV_RECOG3D_TEST_RECOGNIZER_SCENES_HPP
#define OPENCV_RECOG3D_TEST_RECOGNIZER_SCENES_HPP

#include "test_synthetic.hpp"

#include <cstring>
#include <string>

namespace opencv_test {
namespace recog3d_test {

inline std::vector<Point2d> viewCorners(Size s)
{
    return { Point2d(0, 0), Point2d(s.width - 1, 0), Point2d(s.width - 1, s.height - 1), Point2d(0, s.height - 1) };
}

inline double maxCornerDistance(const Matx33d& A, const Matx33d& B, Size s)
{
    double d = 0;
    for (const Point2d& c : viewCorners(s))
        d = std::max(d, cv::norm(mapPoint(A, c) - mapPoint(B, c)));
    return d;
}

//! Seeded uniform noise blurred at 2 px: many distinct SIFT features, none repeated.
inline Mat noiseImage(Size size, uint64 seed)
{
    RNG rng(seed);
    Mat img(size, CV_8UC1);
    rng.fill(img, RNG::UNIFORM, 0, 256);
    GaussianBlur(img, img, Size(0, 0), 2);
    normalize(img, img, 0, 255, NORM_MINMAX);
    return img;
}

//! Pastes `object` warped by H into `image`.
inline void pasteWarped(Mat& image, const Mat& object, const Matx33d& H)
{
    Mat warped, mask;
    warpPerspective(object, warped, Mat(H), image.size(), INTER_LINEAR);
    warpPerspective(Mat(object.size(), CV_8U, Scalar(255)), mask, Mat(H), image.size(), INTER_NEAREST);
    erode(mask, mask, Mat());
    warped.copyTo(image, mask);
}

template <typename M> inline bool sameBits(const M& x, const M& y)
{
    return std::memcmp(x.val, y.val, sizeof(x.val)) == 0;
}

//! Same detections, bit for bit (transforms, the second plane, F and the pose compared exactly).
inline void expectSameDetections(const std::vector<Detection>& a, const std::vector<Detection>& b,
                                 const std::string& where)
{
    ASSERT_EQ(a.size(), b.size()) << where;
    for (size_t k = 0; k < a.size(); k++)
    {
        EXPECT_EQ(a[k].view, b[k].view) << where;
        EXPECT_EQ(a[k].label, b[k].label) << where;
        EXPECT_EQ(a[k].score, b[k].score) << where;
        EXPECT_EQ(a[k].numInliers, b[k].numInliers) << where;
        EXPECT_EQ(a[k].support, b[k].support) << where;
        EXPECT_EQ(a[k].lenientScore, b[k].lenientScore) << where;
        EXPECT_EQ(a[k].has3D, b[k].has3D) << where;
        EXPECT_EQ(a[k].geometry.decision, b[k].geometry.decision) << where;
        EXPECT_EQ(a[k].geometry.inliers2, b[k].geometry.inliers2) << where;
        EXPECT_EQ(a[k].geometry.consistencyError, b[k].geometry.consistencyError) << where;
        EXPECT_EQ(a[k].geometry.hasPose, b[k].geometry.hasPose) << where;
        EXPECT_TRUE(sameBits(a[k].transform, b[k].transform)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.H2, b[k].geometry.H2)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.F, b[k].geometry.F)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.R, b[k].geometry.R)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.t, b[k].geometry.t)) << where;
        ASSERT_EQ(a[k].inliers.size(), b[k].inliers.size()) << where;
        for (size_t i = 0; i < a[k].inliers.size(); i++)
            EXPECT_TRUE(a[k].inliers[i].queryIdx == b[k].inliers[i].queryIdx &&
                        a[k].inliers[i].trainIdx == b[k].inliers[i].trainIdx)
                << where;
    }
}

// A textured box with two visible faces rendered from two known cameras. The faces are
// two planes: H1 from one face, H2 from the other, and the 3D check must accept with the
// right relative pose.
struct BoxRender
{
    Mat image;
    Matx33d R;  // world -> camera
    Vec3d t;
};

inline BoxRender renderBox(const Matx33d& K, double azimuthDeg, const std::vector<Mat>& faces,
                           uint64 backgroundSeed)
{
    BoxRender r;
    const Size size(640, 480);
    r.image = texturedImage(size, backgroundSeed);
    const double az = azimuthDeg * CV_PI / 180.;
    const Vec3d C(4.5 * std::sin(az), -1.2, -4.5 * std::cos(az));  // camera centre, looking at the origin
    const Vec3d z = -C * (1. / cv::norm(C));
    Vec3d x = Vec3d(0, 1, 0).cross(z);
    x *= 1. / cv::norm(x);
    const Vec3d y = z.cross(x);
    r.R = Matx33d(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]);
    r.t = -(r.R * C);
    // Cube [-1, 1]^3: face 0 at z = -1 (u along +x), face 1 at x = -1 (u along -z... +z).
    const Vec3d origin[2] = { Vec3d(-1, -1, -1), Vec3d(-1, -1, 1) };
    const Vec3d U[2] = { Vec3d(2, 0, 0), Vec3d(0, 0, -2) };
    const Vec3d V[2] = { Vec3d(0, 2, 0), Vec3d(0, 2, 0) };
    for (int f = 0; f < 2; f++)
    {
        const Mat& tex = faces[f];
        const Vec3d su = r.R * U[f] * (1. / (tex.cols - 1)), sv = r.R * V[f] * (1. / (tex.rows - 1));
        const Vec3d o = r.R * origin[f] + r.t;
        const Matx33d P = K * Matx33d(su[0], sv[0], o[0], su[1], sv[1], o[1], su[2], sv[2], o[2]);
        Mat warped, mask;
        warpPerspective(tex, warped, Mat(P), size, INTER_LINEAR);
        warpPerspective(Mat(tex.size(), CV_8U, Scalar(255)), mask, Mat(P), size, INTER_NEAREST);
        erode(mask, mask, Mat());
        warped.copyTo(r.image, mask);
    }
    return r;
}

//! The two-face box seen from -45 (training view) and -30 degrees (query), known K.
struct BoxPair
{
    Matx33d K = intrinsics(700, Size(640, 480));
    BoxRender view, query;
    BoxPair()
    {
        const std::vector<Mat> faces = { texturedImage(Size(400, 400), 21), texturedImage(Size(400, 400), 22) };
        view = renderBox(K, -45, faces, 30);
        query = renderBox(K, -30, faces, 31);
    }
    //! Relative motion view camera -> query camera: X_q = R X_v + t.
    Matx33d relativeR() const { return query.R * view.R.t(); }
    Vec3d relativeT() const { return query.t - relativeR() * view.t; }
    //! A homography3d recognizer trained on the view, and the query's features.
    Ptr<HoughRecognizer> trained(double acceptFraction, std::vector<KeyPoint>& kps, Mat& desc) const
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create();
        rec->setMethod(RECOG3D_HOMOGRAPHY_3D);
        rec->getHomographyVerifier()->setAcceptFraction(acceptFraction);
        rec->addView(view.image, "box");
        rec->train();
        rec->getDatabase()->detectAndCompute(query.image, kps, desc);
        return rec;
    }
};

//! The data files beside the model `path` that save() wrote (<name>.<token>.data).
inline std::vector<String> dataFilesOf(const std::string& path)
{
    std::vector<String> found;
    glob(path + ".*.data", found, false);
    return found;
}

//! Removes the model file `path` and the data files beside it.
inline void removeModel(const std::string& path)
{
    for (const String& f : dataFilesOf(path))
        std::remove(f.c_str());
    std::remove(path.c_str());
}

/** `model` (a saved recognizer) as an older build wrote it: the recognizer's format version set
to `version` and the line of `key` (a value that version lacks; empty: none) removed. */
inline std::string olderModel(const std::string& model, int version, const std::string& key)
{
    CV_Assert(model.find("format_version: ") < model.find("hough:"));  // the recognizer's own header comes first
    return olderFormat(model, version, key);
}

/** A RECOG3D_COMBINED candidate of `label` with every classifier's score given (NaN: not reported). */
inline Detection candidate(const String& label, double tiered, double lowe, double h1Inliers, double h1Accepted,
                    double strict)
{
    Detection d;
    d.view = 0;
    d.label = label;
    d.method = RECOG3D_COMBINED;
    d.classifierScores = { tiered, lowe, h1Inliers, h1Accepted, strict };
    d.score = tiered;
    return d;
}

//! A recognizer trained on one view, the image at `viewPath` labelled "box".
inline Ptr<HoughRecognizer> boxRecognizer(const std::string& viewPath)
{
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addView(imread(viewPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    return rec;
}

} // namespace recog3d_test
} // namespace opencv_test

#endif
