// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Synthetic scenes with known geometry: planes seen by calibrated cameras,
// keypoints carried through the true homography (position, local scale and
// local rotation), plus outlier matches. Seeded. Shared by test/ and perf/.
#ifndef OPENCV_RECOG3D_TEST_SYNTHETIC_HPP
#define OPENCV_RECOG3D_TEST_SYNTHETIC_HPP

#include "opencv2/recog3d.hpp"
#include "opencv2/imgproc.hpp"

#include <algorithm>
#include <vector>

namespace opencv_test {
namespace recog3d_test {

using namespace cv;

inline Matx33d rotationY(double deg)
{
    const double a = deg * CV_PI / 180.;
    return Matx33d(std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a));
}

inline Matx33d rotationX(double deg)
{
    const double a = deg * CV_PI / 180.;
    return Matx33d(1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a));
}

inline Matx33d intrinsics(double f, Size size)
{
    return Matx33d(f, 0, (size.width - 1) * 0.5, 0, f, (size.height - 1) * 0.5, 0, 0, 1);
}

//! Homography induced by plane n^T X = d (camera-1 coordinates) for X2 = R X1 + t.
inline Matx33d planeHomography(const Matx33d& K1, const Matx33d& K2, const Matx33d& R, const Vec3d& t, const Vec3d& n,
                               double d)
{
    Matx33d H = K2 * (R + t * n.t() * (1. / d)) * K1.inv();
    return H * (1. / H(2, 2));
}

/** Camera 2 looks at the point C = (0, 0, depth) of camera 1 after rotating by
`degrees` about the y axis through C (out-of-plane rotation of a fronto-parallel plane). */
inline void orbitCamera(double degrees, double depth, Matx33d& R, Vec3d& t, double tilt = 0.)
{
    R = rotationX(tilt) * rotationY(degrees);
    const Vec3d C(0, 0, depth);
    t = C - R * C;
}

/** H of the plane z = 3 in front of camera 1 seen by camera 2 after orbitCamera(degrees,
3, tilt); both cameras have intrinsics(focal, size). */
inline Matx33d orbitPlaneHomography(double degrees, double tilt = 10., double focal = 600.,
                                    Size size = Size(640, 480))
{
    Matx33d R;
    Vec3d t;
    orbitCamera(degrees, 3., R, t, tilt);
    const Matx33d K = intrinsics(focal, size);
    return planeHomography(K, K, R, t, Vec3d(0, 0, 1), 3.);
}

inline Point2d mapPoint(const Matx33d& H, const Point2d& p)
{
    const Vec3d q = H * Vec3d(p.x, p.y, 1);
    return Point2d(q[0] / q[2], q[1] / q[2]);
}

/** A generator for noise only, seeded from `seed`. cv::RNG is a multiply-with-carry
generator, and a gaussian drawn right after a uniform depends on it: after
uniform(0, 640), the mean of gaussian(1) runs from -1.36 to +1.35 over the eight 80 px
bins of the uniform (measured, 100000 draws). Pixel noise drawn from the stream that
drew the positions is then a function of the position (a warp, not noise); drawn from a
stream of gaussians alone it is not (means within 0.005, variances within 0.02). */
inline RNG noiseGenerator(uint64 seed)
{
    return RNG(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull);
}

/** Keypoint of the query that the true H makes of a training keypoint (local scale and
rotation), with gaussian position and log-scale noise drawn from `noise` (see
noiseGenerator()). */
inline KeyPoint mapKeypoint(const Matx33d& H, const KeyPoint& k, RNG& noise, double posNoise, double scaleNoise)
{
    const Point2d p(k.pt);
    const Point2d q = mapPoint(H, p);
    const double eps = 1e-3;
    const Point2d qx = mapPoint(H, p + Point2d(eps, 0)), qy = mapPoint(H, p + Point2d(0, eps));
    const Matx22d J((qx.x - q.x) / eps, (qy.x - q.x) / eps, (qx.y - q.y) / eps, (qy.y - q.y) / eps);
    const double scale = std::sqrt(std::abs(J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0)));
    const double a = k.angle * CV_PI / 180.;
    const Vec2d d = J * Vec2d(std::cos(a), std::sin(a));
    double angle = std::atan2(d[1], d[0]) * 180. / CV_PI;
    if (angle < 0)
        angle += 360.;
    KeyPoint out = k;
    out.pt = Point2f((float)(q.x + noise.gaussian(posNoise)), (float)(q.y + noise.gaussian(posNoise)));
    out.size = (float)(k.size * scale * std::exp(noise.gaussian(scaleNoise)));
    out.angle = (float)angle;
    return out;
}

struct PlaneScene
{
    std::vector<KeyPoint> train, query;
    std::vector<DMatch> matches;  // imgIdx 0
    std::vector<char> isInlier;   // per match
    Matx33d H;
    Size trainSize, querySize;
};

/** Matches for one plane: `nInliers` correct ones carried through H (with noise), and
`nOutliers` wrong ones (random query keypoints paired with random training keypoints).
Matches are shuffled. */
inline PlaneScene makePlaneScene(const Matx33d& H, int nInliers, int nOutliers, uint64 seed, double posNoise = 1.,
                                 Size trainSize = Size(640, 480), Size querySize = Size(640, 480))
{
    RNG rng(seed), noise = noiseGenerator(seed);
    PlaneScene s;
    s.H = H;
    s.trainSize = trainSize;
    s.querySize = querySize;
    while ((int)s.matches.size() < nInliers)
    {
        KeyPoint k(Point2f(rng.uniform(0.f, (float)trainSize.width - 1), rng.uniform(0.f, (float)trainSize.height - 1)),
                   rng.uniform(3.f, 24.f), rng.uniform(0.f, 360.f));
        const KeyPoint q = mapKeypoint(H, k, noise, posNoise, 0.1);
        if (q.pt.x < 0 || q.pt.y < 0 || q.pt.x > querySize.width - 1 || q.pt.y > querySize.height - 1)
            continue;
        s.matches.push_back(DMatch((int)s.query.size(), (int)s.train.size(), 0, 0.f));
        s.isInlier.push_back(1);
        s.train.push_back(k);
        s.query.push_back(q);
    }
    for (int i = 0; i < nOutliers; i++)
    {
        KeyPoint k(Point2f(rng.uniform(0.f, (float)trainSize.width - 1), rng.uniform(0.f, (float)trainSize.height - 1)),
                   rng.uniform(3.f, 24.f), rng.uniform(0.f, 360.f));
        KeyPoint q(Point2f(rng.uniform(0.f, (float)querySize.width - 1), rng.uniform(0.f, (float)querySize.height - 1)),
                   rng.uniform(3.f, 24.f), rng.uniform(0.f, 360.f));
        s.matches.push_back(DMatch((int)s.query.size(), (int)s.train.size(), 0, 0.f));
        s.isInlier.push_back(0);
        s.train.push_back(k);
        s.query.push_back(q);
    }
    std::vector<int> order(s.matches.size());
    for (size_t i = 0; i < order.size(); i++)
        order[i] = (int)i;
    for (size_t i = order.size(); i > 1; i--)
        std::swap(order[i - 1], order[rng.uniform(0, (int)i)]);
    std::vector<DMatch> m(s.matches.size());
    std::vector<char> in(s.matches.size());
    for (size_t i = 0; i < order.size(); i++)
    {
        m[i] = s.matches[order[i]];
        in[i] = s.isInlier[order[i]];
    }
    s.matches.swap(m);
    s.isInlier.swap(in);
    return s;
}

/** Two planes under one camera motion, a box corner: the left half of the training view is
plane A (fronto-parallel at depth 3), the right half plane B (turned by 50 degrees about the
seam), the camera orbits by 25 degrees. Half of the inliers lie on each plane; the outliers
cover the whole view. `H` is plane A's homography, `H2` plane B's. Shuffled, seeded. */
struct TwoPlaneScene : PlaneScene
{
    Matx33d H2;
};

inline TwoPlaneScene makeBoxCornerScene(int matches, int inlierPct, uint64 seed)
{
    const Size size(640, 480), half(320, 480);
    const Matx33d K = intrinsics(600, size);
    Matx33d R;
    Vec3d t;
    orbitCamera(25., 3., R, t, 5.);
    const double a = 50. * CV_PI / 180.;
    const Vec3d nB(std::sin(a), 0, std::cos(a));
    const Matx33d HA = planeHomography(K, K, R, t, Vec3d(0, 0, 1), 3.);
    const Matx33d HB = planeHomography(K, K, R, t, nB, nB.dot(Vec3d(0, 0, 3.)));
    const Matx33d shift(1, 0, 320, 0, 1, 0, 0, 0, 1);
    const int nIn = matches * inlierPct / 100, nOut = matches - nIn;
    // Plane B is generated on a 320-wide view and moved to the right half.
    const PlaneScene a1 = makePlaneScene(HA, nIn / 2, nOut / 2, seed, 1., half, size);
    PlaneScene b1 = makePlaneScene(HB * shift, nIn - nIn / 2, nOut - nOut / 2, seed + 1, 1., half, size);
    for (KeyPoint& k : b1.train)
        k.pt.x += 320.f;
    TwoPlaneScene s;
    s.H = HA;
    s.H2 = HB;
    s.trainSize = size;
    s.querySize = size;
    for (const PlaneScene* p : { &a1, (const PlaneScene*)&b1 })
    {
        const int q0 = (int)s.query.size(), t0 = (int)s.train.size();
        s.query.insert(s.query.end(), p->query.begin(), p->query.end());
        s.train.insert(s.train.end(), p->train.begin(), p->train.end());
        for (size_t i = 0; i < p->matches.size(); i++)
        {
            s.matches.push_back(DMatch(p->matches[i].queryIdx + q0, p->matches[i].trainIdx + t0, 0, 0.f));
            s.isInlier.push_back(p->isInlier[i]);
        }
    }
    RNG rng(seed + 2);
    for (size_t i = s.matches.size(); i > 1; i--)
    {
        const int j = rng.uniform(0, (int)i);
        std::swap(s.matches[i - 1], s.matches[j]);
        std::swap(s.isInlier[i - 1], s.isInlier[j]);
    }
    return s;
}

//! Mean transfer error of `H` against `truth` over a grid on the training view.
inline double meanTransferError(const Matx33d& H, const Matx33d& truth, Size trainSize)
{
    double sum = 0;
    int n = 0;
    for (int y = 0; y <= 10; y++)
        for (int x = 0; x <= 10; x++)
        {
            const Point2d p(x * (trainSize.width - 1) / 10., y * (trainSize.height - 1) / 10.);
            sum += cv::norm(mapPoint(H, p) - mapPoint(truth, p));
            n++;
        }
    return sum / n;
}

//! A textured image (seeded): blobs, lines and text at random, so SIFT finds many distinct keypoints.
inline Mat texturedImage(Size size, uint64 seed)
{
    RNG rng(seed);
    Mat img(size, CV_8UC1);
    rng.fill(img, RNG::UNIFORM, 60, 200);
    GaussianBlur(img, img, Size(0, 0), 3);
    for (int i = 0; i < 120; i++)
    {
        const Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
        const int r = rng.uniform(3, 25);
        const int shade = rng.uniform(0, 256);
        switch (rng.uniform(0, 3))
        {
        case 0: circle(img, c, r, Scalar(shade), -1, LINE_AA); break;
        case 1: rectangle(img, c, c + Point(r, rng.uniform(3, 25)), Scalar(shade), -1); break;
        default:
            putText(img, std::string(1, (char)('A' + rng.uniform(0, 26))), c, FONT_HERSHEY_SIMPLEX, r / 10. + 0.5,
                    Scalar(shade), 2, LINE_AA);
        }
    }
    return img;
}

} // namespace recog3d_test
} // namespace opencv_test

#endif
