// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The two-plane check (paper 3.2.2, Eq. 4-7). With H_i = A + e' v_i^T for two planes,
// G = H2^-1 H1 = I + H2^-1 e' (v1 - v2)^T has a double eigenvalue (the points of the
// planes' intersection line) and a single one whose eigenvector is the epipole e in
// image 1; H_i e ~ e' and F = [H_i e]x H_i. Eigenvalues come from the characteristic
// cubic so that a complex pair (noise splitting the double eigenvalue) is handled
// explicitly.
#include "precomp.hpp"
#include "geometry.hpp"
#include "two_plane.hpp"

#include <complex>

namespace cv {
namespace recog3d {
namespace {

typedef std::complex<double> Complex;

//! Scales H to determinant 1 (sign kept positive); false when H is nearly singular.
bool unitDeterminant(Matx33d& H)
{
    const double n = norm(H);
    const double d = determinant(H);
    if (!(n > 0) || !(std::abs(d) > 1e-10 * n * n * n))
        return false;
    H *= 1. / std::cbrt(d);
    return true;
}

//! Eigenvalues of a real 3x3 matrix from its characteristic polynomial.
void eigenvalues3(const Matx33d& G, Complex lambda[3])
{
    const double c2 = trace(G);
    const double c1 = G(0, 0) * G(1, 1) - G(0, 1) * G(1, 0) + G(0, 0) * G(2, 2) - G(0, 2) * G(2, 0) +
                      G(1, 1) * G(2, 2) - G(1, 2) * G(2, 1);
    const double c0 = determinant(G);
    Vec4d coeffs(1., -c2, c1, -c0);
    Vec3d roots;
    const int n = solveCubic(coeffs, roots);
    if (n >= 3)
    {
        for (int i = 0; i < 3; i++)
            lambda[i] = Complex(roots[i], 0);
        return;
    }
    // One real root r; the other two solve x^2 - (c2 - r) x + c0 / r = 0.
    const double r = roots[0];
    const double sum = c2 - r, prod = std::abs(r) > 1e-300 ? c0 / r : 0.;
    const Complex disc = std::sqrt(Complex(sum * sum / 4 - prod, 0));
    lambda[0] = Complex(r, 0);
    lambda[1] = sum / 2 + disc;
    lambda[2] = sum / 2 - disc;
}

//! Null vector of (G - lambda I): the largest cross product of two of its rows.
Vec3d nullVector(const Matx33d& G, double lambda)
{
    const Matx33d M = G - lambda * Matx33d::eye();
    const Vec3d r0(M(0, 0), M(0, 1), M(0, 2)), r1(M(1, 0), M(1, 1), M(1, 2)), r2(M(2, 0), M(2, 1), M(2, 2));
    Vec3d best = r0.cross(r1);
    const Vec3d c1 = r0.cross(r2), c2 = r1.cross(r2);
    if (norm(c1) > norm(best))
        best = c1;
    if (norm(c2) > norm(best))
        best = c2;
    const double n = norm(best);
    return n > 0 ? best * (1. / n) : Vec3d(0, 0, 0);
}

double symmetricPartNorm(const Matx33d& H, const Matx33d& F) { return norm(H.t() * F + F.t() * H); }

//! Sign convention for reported F: the entry of largest magnitude is positive.
Matx33d canonicalSign(const Matx33d& F)
{
    int k = 0;
    for (int i = 1; i < 9; i++)
        if (std::abs(F.val[i]) > std::abs(F.val[k]))
            k = i;
    return F.val[k] < 0 ? -F : F;
}

} // namespace

TwoPlaneResult checkTwoPlanes(const Matx33d& H1, const Matx33d& H2, const std::vector<Point2d>& p1,
                              const std::vector<Point2d>& p2, const TwoPlaneThresholds& thresholds)
{
    TwoPlaneResult res;
    res.H1 = H1;
    res.H2 = H2;
    if (!isFinite(H1) || !isFinite(H2))
    {
        res.flags |= TWO_PLANE_NONFINITE;
        return res;
    }
    for (size_t i = 0; i < p1.size(); i++)
        if (!std::isfinite(p1[i].x) || !std::isfinite(p1[i].y) || !std::isfinite(p2[i].x) || !std::isfinite(p2[i].y))
        {
            res.flags |= TWO_PLANE_NONFINITE;
            return res;
        }
    const Matx33d T1 = hartleyTransform(p1.data(), (int)p1.size());
    const Matx33d T2 = hartleyTransform(p2.data(), (int)p2.size());
    Matx33d A1 = T2 * H1 * T1.inv(), A2 = T2 * H2 * T1.inv();
    if (!unitDeterminant(A1) || !unitDeterminant(A2))
    {
        res.flags |= TWO_PLANE_SINGULAR;
        return res;
    }
    const Matx33d G = A2.inv() * A1;
    // A re-discovered plane: G close to a multiple of the identity.
    const double tg = trace(G) / 3.;
    res.parallax = std::abs(tg) > 0 ? norm(G - tg * Matx33d::eye()) / std::abs(tg) : 0.;
    if (!(res.parallax >= thresholds.minEigenGap))
    {
        res.flags |= TWO_PLANE_SAME_PLANE;
        return res;
    }
    Complex lambda[3];
    eigenvalues3(G, lambda);
    int k = -1;
    double gap = -1;
    for (int i = 0; i < 3; i++)
    {
        if (std::abs(lambda[i].imag()) > 1e-12 * std::abs(lambda[i]))
            continue;  // the single eigenvalue is real; a complex pair is the split double one
        const Complex others = (lambda[(i + 1) % 3] + lambda[(i + 2) % 3]) * 0.5;
        const double d = std::abs(lambda[i] - others);
        if (d > gap)
        {
            gap = d;
            k = i;
        }
    }
    double scale = 0;
    for (int i = 0; i < 3; i++)
        scale = std::max(scale, std::abs(lambda[i]));
    res.eigenGap = k >= 0 && scale > 0 ? gap / scale : 0.;
    if (k < 0 || res.eigenGap < thresholds.minEigenGap)
    {
        res.flags |= TWO_PLANE_SMALL_EIGEN_GAP;
        return res;
    }
    const Vec3d e = nullVector(G, lambda[k].real());
    if (norm(e) == 0)
    {
        res.flags |= TWO_PLANE_SMALL_EIGEN_GAP;
        return res;
    }
    // Eq. 5: F1 from H2, F2 from H1; Eq. 7 tests each H against the other's F.
    const Matx33d F1 = unitFrobenius(skew(A2 * e) * A2);
    const Matx33d F2 = unitFrobenius(skew(A1 * e) * A1);
    res.consistencyError = std::max(symmetricPartNorm(A1, F1), symmetricPartNorm(A2, F2));
    res.relativeError = res.consistencyError / res.parallax;

    const Matx33d Fn = unitFrobenius(F1 + (F1.dot(F2) >= 0 ? F2 : -F2));
    res.F = canonicalFundamental(T2.t() * Fn * T1);
    Vec3d e1 = T1.inv() * e, e2 = T2.inv() * (A1 * e);
    res.epipole1 = e1 * (1. / norm(e1));
    res.epipole2 = e2 * (1. / norm(e2));
    if (!p1.empty())
    {
        res.sampsonError = medianSampson(res.F, p1, p2);
        std::vector<double> s(p1.size());
        for (size_t i = 0; i < p1.size(); i++)
        {
            Point2d a, b;
            s[i] = project(H1, p1[i], a) && project(H2, p1[i], b) ? norm(a - b) : 0.;
        }
        std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
        res.parallaxPx = s[s.size() / 2];
    }
    res.decision = res.consistencyError <= thresholds.maxError && res.relativeError <= thresholds.maxRelativeError ? TWO_PLANE_CONSISTENT
                                                                                              : TWO_PLANE_INCONSISTENT;
    return res;
}

Matx33d canonicalFundamental(const Matx33d& F)
{
    return canonicalSign(unitFrobenius(F));
}

double medianSampson(const Matx33d& F, const std::vector<Point2d>& p1, const std::vector<Point2d>& p2)
{
    std::vector<double> s(p1.size());
    for (size_t i = 0; i < p1.size(); i++)
        s[i] = sampson(F, p1[i], p2[i]);
    std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
    return s[s.size() / 2];
}

} // namespace recog3d
} // namespace cv
