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
inline double damp(double e)
{
    return e >= 0 ? std::log1p(e) : -std::log1p(-e);
}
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

/** (u, v) = the image of p under h, and iw = 1 / w; false when p maps through or
beyond the line at infinity (w <= 1e-9: the fit keeps w > 0 on its support). */
inline bool mapPoint(const HomographyParams& h, const Point2d& p, double& u, double& v, double& iw)
{
    const double w = h[6] * p.x + h[7] * p.y + 1.;
    if (!(w > 1e-9))
        return false;
    iw = 1. / w;
    u = (h[0] * p.x + h[1] * p.y + h[2]) * iw;
    v = (h[3] * p.x + h[4] * p.y + h[5]) * iw;
    return true;
}

/** Damped residual r = sigma f(e / sigma) of one correspondence (two components, pixels)
and, when J is given, its Jacobian with respect to h. False when the point maps
through the line at infinity. */
inline bool dampedResidual(const HomographyParams& h, const Point2d& p1, const Point2d& p2, double pxPerUnit,
                           double sigma, Vec2d& r, Matx<double, 2, 8>* J)
{
    const double x = p1.x, y = p1.y;
    double u, v, iw;
    if (!mapPoint(h, p1, u, v, iw))
        return false;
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

/** The sums of dampedNormalEquations(): the 25 weighted monomials of (x, y) that J^T J is made
of, the 8 of J^T r, and the cost. Monomial order: xx, xy, yy, x, y, 1. */
struct NormalSums
{
    double A[6] = { 0 }, B[6] = { 0 }, C[5] = { 0 }, D[5] = { 0 }, E[3] = { 0 };
    double R0[3] = { 0 }, R1[3] = { 0 }, R2[2] = { 0 };
    double cost = 0;
};

/** Accumulates NormalSums over the points in one pass (each residual's log1p once, for the
cost and the Jacobian together); false when a point maps through the line at infinity. */
inline bool accumulateNormalSums(const HomographyParams& h, const Point2d* p1, const Point2d* p2, int n,
                                 double pxPerUnit, double sigma, NormalSums& S)
{
    for (int i = 0; i < n; i++)
    {
        const double x = p1[i].x, y = p1[i].y;
        double u, v, iw;
        if (!mapPoint(h, p1[i], u, v, iw))
            return false;
        const double tx = (p2[i].x - u) * pxPerUnit / sigma, ty = (p2[i].y - v) * pxPerUnit / sigma;
        const double r0 = sigma * damp(tx), r1 = sigma * damp(ty);
        S.cost += r0 * r0 + r1 * r1;
        const double gx = -dampDerivative(tx) * pxPerUnit * iw;
        const double gy = -dampDerivative(ty) * pxPerUnit * iw;
        const double m[6] = { x * x, x * y, y * y, x, y, 1. };
        const double a = gx * gx, b = gy * gy;
        const double ca = -a * u, db = -b * v, e = a * u * u + b * v * v;
        for (int k = 0; k < 6; k++)
        {
            S.A[k] += a * m[k];
            S.B[k] += b * m[k];
        }
        for (int k = 0; k < 5; k++)
        {
            S.C[k] += ca * m[k];
            S.D[k] += db * m[k];
        }
        for (int k = 0; k < 3; k++)
            S.E[k] += e * m[k];
        const double s0 = gx * r0, s1 = gy * r1, s2 = -(s0 * u + s1 * v);
        for (int k = 0; k < 3; k++)
        {
            S.R0[k] += s0 * m[3 + k];
            S.R1[k] += s1 * m[3 + k];
        }
        S.R2[0] += s2 * x;
        S.R2[1] += s2 * y;
    }
    return true;
}

/** Cost (sum of squared damped residuals) at h and, in the same pass, the normal
equations J^T J (upper triangle of the first `active` parameters; the rest zero) and
J^T r. Returns +inf when a point maps through the line at infinity.

The Jacobian rows of a point are gx (x, y, 1, 0, 0, 0, -u x, -u y) and
gy (0, 0, 0, x, y, 1, -v x, -v y), so J^T J is a sum of 25 weighted monomials of
(x, y) instead of 36 products of two 2-vectors: 25 multiply-adds per point
(accumulateNormalSums()); they are then placed into the matrix. */
inline double dampedNormalEquations(const HomographyParams& h, const Point2d* p1, const Point2d* p2, int n,
                                    double pxPerUnit, double sigma, int active, Matx<double, 8, 8>& JtJ,
                                    HomographyParams& Jtr)
{
    NormalSums S;
    if (!accumulateNormalSums(h, p1, p2, n, pxPerUnit, sigma, S))
        return std::numeric_limits<double>::infinity();
    JtJ = Matx<double, 8, 8>::zeros();
    // Rows 0-2 and 3-5: the affine blocks over (x, y, 1).
    const int pq[3][3] = { { 0, 1, 3 }, { 1, 2, 4 }, { 3, 4, 5 } };
    for (int r = 0; r < 3; r++)
        for (int s = r; s < 3; s++)
        {
            JtJ(r, s) = S.A[pq[r][s]];
            JtJ(3 + r, 3 + s) = S.B[pq[r][s]];
        }
    for (int k = 0; k < 3; k++)
        Jtr[k] = S.R0[k], Jtr[3 + k] = S.R1[k];
    if (active > 6)
    {
        // Columns 6-7 over (x, y) times rows (x, y, 1), and the projective block.
        const int pc[3][2] = { { 0, 1 }, { 1, 2 }, { 3, 4 } };
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 2; s++)
            {
                JtJ(r, 6 + s) = S.C[pc[r][s]];
                JtJ(3 + r, 6 + s) = S.D[pc[r][s]];
            }
        JtJ(6, 6) = S.E[0];
        JtJ(6, 7) = S.E[1];
        JtJ(7, 7) = S.E[2];
        Jtr[6] = S.R2[0];
        Jtr[7] = S.R2[1];
    }
    else
        Jtr[6] = Jtr[7] = 0.;
    return S.cost;
}


/** Largest displacement, in pixels, between the images under a and b of the corners of
the square [-1.5, 1.5]^2 of normalised coordinates (which holds the Hartley-normalised
points but for a few far ones). */
inline double maxShift(const HomographyParams& a, const HomographyParams& b, double pxPerUnit)
{
    double worst = 0;
    for (int k = 0; k < 4; k++)
    {
        const double x = k & 1 ? 1.5 : -1.5, y = k & 2 ? 1.5 : -1.5;
        const double wa = a[6] * x + a[7] * y + 1., wb = b[6] * x + b[7] * y + 1.;
        const double dx = (a[0] * x + a[1] * y + a[2]) / wa - (b[0] * x + b[1] * y + b[2]) / wb;
        const double dy = (a[3] * x + a[4] * y + a[5]) / wa - (b[3] * x + b[4] * y + b[5]) / wb;
        worst = std::max(worst, std::sqrt(dx * dx + dy * dy));
    }
    return worst * pxPerUnit;
}

//! Marquardt damping below which a step is close to the Gauss-Newton step.
const double kSmallDamping = 1e-2;
//! A Gauss-Newton-like step that moves the model by less than this (pixels) ends the fit.
const double kConvergedShiftPx = 1e-2;
//! Damping floor of a warm start (the fit continues near a minimum).
const double kWarmDamping = 1e-4;

/** When to give a fit up as going nowhere: the first time it has taken `afterSteps`
accepted steps with the damping down to kSmallDamping (steps close to Gauss-Newton's),
fewer than `minPoints` of its points have both residual components within `radiusPx`
pixels. Such a fit is on matches that no homography explains (a Hough bin of
chance votes), and would otherwise creep on to maxIterations. minPoints 0: never. */
struct FitAbandon
{
    int minPoints = 0;
    double radiusPx = 0;
    int afterSteps = 0;
};

//! Whether at least `enough` points have both residual components within `radiusPx` pixels.
inline bool enoughWithin(const HomographyParams& h, const Point2d* p1, const Point2d* p2, int n, double pxPerUnit,
                         double radiusPx, int enough)
{
    const double limit = radiusPx / pxPerUnit;  // normalised units
    int count = 0;
    for (int i = 0; i < n && count < enough; i++)
    {
        double u, v, iw;
        if (mapPoint(h, p1[i], u, v, iw) && std::abs(p2[i].x - u) <= limit && std::abs(p2[i].y - v) <= limit)
            count++;
    }
    return count >= enough;
}

/** The Marquardt step on the first `n` unknowns, (JtJ + lambda diag(JtJ)) step = -Jtr, the
others 0. Solving the n x n block gives the bits the 8 x 8 system with unit rows for the
fixed unknowns gives (their rows and columns only add exact zeros), at 6^3 / 8^3 the cost. */
template <int n>
inline bool dampedStep(const Matx<double, 8, 8>& JtJ, const HomographyParams& Jtr, double lambda, HomographyParams& step)
{
    Matx<double, n, n> A;
    Vec<double, n> b, x;
    for (int a = 0; a < n; a++)
    {
        for (int c = 0; c < n; c++)
            A(a, c) = JtJ(a, c);
        A(a, a) += lambda * std::max(JtJ(a, a), 1e-12);
        b[a] = -Jtr[a];
    }
    if (!choleskySolve(A, b, x))
        return false;
    step = HomographyParams::all(0.);
    for (int a = 0; a < n; a++)
        step[a] = x[a];
    return true;
}

/** Levenberg-Marquardt on the damped cost. `affineOnly` keeps h[6] = h[7] fixed
(used when the support is too small for eight unknowns). Returns the final cost;
`iterations` receives the accepted steps. A trial point is evaluated with its normal
equations, so an accepted step needs no second pass over the points.

The fit stops when a step gains less than 1e-10 of the cost, when a step taken with
little damping moves the model by less than kConvergedShiftPx, when a rejected step
is below 1e-12 (a fit already exact: three seed matches and an affinity), or, given
`abandon`, when it is going nowhere (FitAbandon).

`damping`, when given, carries the Marquardt damping across fits: a value > 0 on
input warm-starts from it (floored at kWarmDamping), otherwise the fit starts heavily
damped (a trust region around the start); on output it holds the final damping. */
inline double minimiseDampedCost(HomographyParams& h, const Point2d* p1, const Point2d* p2, int n, double pxPerUnit,
                                 double sigma, int maxIterations, bool affineOnly, int* iterations = 0,
                                 double* damping = 0, const FitAbandon& abandon = FitAbandon())
{
    bool abandonChecked = abandon.minPoints <= 0;
    const int active = affineOnly ? 6 : 8;
    Matx<double, 8, 8> JtJ, trialJtJ;
    HomographyParams Jtr, trialJtr;
    double lambda = damping && *damping > 0 ? std::max(*damping, kWarmDamping) : -1;
    int accepted = 0;
    double cost = dampedNormalEquations(h, p1, p2, n, pxPerUnit, sigma, active, JtJ, Jtr);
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
            if (!(active == 6 ? dampedStep<6>(JtJ, Jtr, lambda, step) : dampedStep<8>(JtJ, Jtr, lambda, step)))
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
            else if (norm(step) < 1e-12)
                break;  // more damping only shortens a step already too short to gain
            else
                lambda *= 10;
        }
        if (!improved)
            break;
        accepted++;
        const double gain = cost - newCost;
        cost = newCost;
        if (gain <= 1e-10 * cost || norm(step) < 1e-12 ||
            (lambda <= kSmallDamping && maxShift(h - step, h, pxPerUnit) < kConvergedShiftPx))
            break;
        if (!abandonChecked && accepted >= abandon.afterSteps && lambda <= kSmallDamping)
        {
            abandonChecked = true;
            if (!enoughWithin(h, p1, p2, n, pxPerUnit, abandon.radiusPx, abandon.minPoints))
                break;
        }
    }
    if (iterations)
        *iterations = accepted;
    if (damping)
        *damping = lambda;
    return cost;
}

} // namespace recog3d
} // namespace cv

#endif
