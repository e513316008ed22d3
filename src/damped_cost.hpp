// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The damped reprojection cost of the paper (Eq. 2-3) and its Levenberg-Marquardt
// minimiser. H is parametrised by its first eight entries with H(2,2) = 1, in
// Hartley-normalised coordinates; residuals are converted back to pixels
// (`pxPerUnit` = 1 / scale of the query normalisation) before damping, so that
// sigma is in pixels. Everything is fixed-size: the minimiser allocates nothing.
#ifndef OPENCV_RECOG3D_DAMPED_COST_HPP
#define OPENCV_RECOG3D_DAMPED_COST_HPP

#include "precomp.hpp"
#include "geometry.hpp"

namespace cv {
namespace recog3d {

typedef Vec<double, 8> HomographyParams;

//! f(e) = sgn(e) ln(1 + |e|), Eq. 3.
inline double damp(double e) { return e >= 0 ? std::log1p(e) : -std::log1p(-e); }
//! f'(e) = 1 / (1 + |e|).
inline double dampDerivative(double e) { return 1. / (1. + std::abs(e)); }

inline Matx33d paramsToMatrix(const HomographyParams& h)
{
    return Matx33d(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.);
}

//! Scales H so that H(2,2) = 1; false when H(2,2) is too small to do that safely.
inline bool matrixToParams(const Matx33d& H, HomographyParams& h)
{
    const double n = norm(H);
    if (!(std::abs(H(2, 2)) > 1e-8 * n))
        return false;
    for (int i = 0; i < 8; i++)
        h[i] = H.val[i] / H(2, 2);
    return true;
}

/** Damped residual r = sigma f(e / sigma) of one correspondence (two components, pixels)
and, when J is given, its Jacobian with respect to h. False when the point maps
through the line at infinity. */
inline bool dampedResidual(const HomographyParams& h, const Point2d& p1, const Point2d& p2, double pxPerUnit,
                           double sigma, Vec2d& r, Matx<double, 2, 8>* J)
{
    const double x = p1.x, y = p1.y;
    const double w = h[6] * x + h[7] * y + 1.;
    if (!(w > 1e-9))
        return false;
    const double iw = 1. / w;
    const double u = (h[0] * x + h[1] * y + h[2]) * iw;
    const double v = (h[3] * x + h[4] * y + h[5]) * iw;
    const double ex = (p2.x - u) * pxPerUnit, ey = (p2.y - v) * pxPerUnit;
    r[0] = sigma * damp(ex / sigma);
    r[1] = sigma * damp(ey / sigma);
    if (J)
    {
        // d r / d h = f'(e / sigma) d e / d h, with d e / d h = -pxPerUnit d(u, v) / d h.
        const double gx = -dampDerivative(ex / sigma) * pxPerUnit * iw;
        const double gy = -dampDerivative(ey / sigma) * pxPerUnit * iw;
        Matx<double, 2, 8>& j = *J;
        j(0, 0) = gx * x; j(0, 1) = gx * y; j(0, 2) = gx; j(0, 3) = 0; j(0, 4) = 0; j(0, 5) = 0;
        j(0, 6) = -gx * u * x; j(0, 7) = -gx * u * y;
        j(1, 0) = 0; j(1, 1) = 0; j(1, 2) = 0; j(1, 3) = gy * x; j(1, 4) = gy * y; j(1, 5) = gy;
        j(1, 6) = -gy * v * x; j(1, 7) = -gy * v * y;
    }
    return true;
}

//! Sum of squared damped residuals; +inf when a point maps through infinity.
inline double dampedCost(const HomographyParams& h, const Point2d* p1, const Point2d* p2, int n, double pxPerUnit,
                         double sigma)
{
    double c = 0;
    Vec2d r;
    for (int i = 0; i < n; i++)
    {
        if (!dampedResidual(h, p1[i], p2[i], pxPerUnit, sigma, r, 0))
            return std::numeric_limits<double>::infinity();
        c += r[0] * r[0] + r[1] * r[1];
    }
    return c;
}

/** Cost (sum of squared damped residuals) at h and, in the same pass, the normal
equations J^T J (upper triangle of the first `active` parameters) and J^T r. Returns
+inf when a point maps through the line at infinity. One pass per point: each
residual's log1p is computed once for the cost and the Jacobian together. */
inline double dampedNormalEquations(const HomographyParams& h, const Point2d* p1, const Point2d* p2, int n,
                                    double pxPerUnit, double sigma, int active, Matx<double, 8, 8>& JtJ,
                                    HomographyParams& Jtr)
{
    JtJ = Matx<double, 8, 8>::zeros();
    Jtr = HomographyParams::all(0.);
    double c = 0;
    Matx<double, 2, 8> J;
    Vec2d r;
    for (int i = 0; i < n; i++)
    {
        if (!dampedResidual(h, p1[i], p2[i], pxPerUnit, sigma, r, &J))
            return std::numeric_limits<double>::infinity();
        c += r[0] * r[0] + r[1] * r[1];
        for (int a = 0; a < active; a++)
        {
            Jtr[a] += J(0, a) * r[0] + J(1, a) * r[1];
            for (int b = a; b < active; b++)
                JtJ(a, b) += J(0, a) * J(0, b) + J(1, a) * J(1, b);
        }
    }
    return c;
}

/** Levenberg-Marquardt on the damped cost. `affineOnly` keeps h[6] = h[7] fixed
(used when the support is too small for eight unknowns). Returns the final cost;
`iterations` receives the accepted steps. A trial point is evaluated with its normal
equations, so an accepted step needs no second pass over the points. */
inline double minimiseDampedCost(HomographyParams& h, const Point2d* p1, const Point2d* p2, int n, double pxPerUnit,
                                 double sigma, int maxIterations, bool affineOnly, int* iterations = 0)
{
    const int active = affineOnly ? 6 : 8;
    Matx<double, 8, 8> JtJ, trialJtJ;
    HomographyParams Jtr, trialJtr;
    double cost = dampedNormalEquations(h, p1, p2, n, pxPerUnit, sigma, active, JtJ, Jtr);
    double lambda = -1;
    int accepted = 0;
    for (int it = 0; it < maxIterations && std::isfinite(cost); it++)
    {
        for (int a = 0; a < active; a++)
            for (int b = 0; b < a; b++)
                JtJ(a, b) = JtJ(b, a);
        if (lambda < 0)
        {
            double tr = 0;
            for (int a = 0; a < active; a++)
                tr += JtJ(a, a);
            lambda = 1e-3 * tr / active;
        }
        bool improved = false;
        double newCost = cost;
        HomographyParams step;
        for (int tries = 0; tries < 8 && !improved; tries++)
        {
            Matx<double, 8, 8> A = JtJ;
            HomographyParams b = -Jtr;
            for (int a = 0; a < 8; a++)
            {
                if (a < active)
                    A(a, a) += lambda * std::max(JtJ(a, a), 1e-12);
                else
                {
                    A(a, a) = 1.;
                    b[a] = 0.;
                }
            }
            if (!choleskySolve(A, b, step))
            {
                lambda *= 10;
                continue;
            }
            const HomographyParams trial = h + step;
            newCost = dampedNormalEquations(trial, p1, p2, n, pxPerUnit, sigma, active, trialJtJ, trialJtr);
            if (newCost < cost)
            {
                h = trial;
                JtJ = trialJtJ;
                Jtr = trialJtr;
                improved = true;
                lambda = std::max(lambda * 0.3, 1e-12);
            }
            else
                lambda *= 10;
        }
        if (!improved)
            break;
        accepted++;
        const double gain = cost - newCost;
        cost = newCost;
        if (gain <= 1e-10 * cost || norm(step) < 1e-12)
            break;
    }
    if (iterations)
        *iterations = accepted;
    return cost;
}

} // namespace recog3d
} // namespace cv

#endif
