// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Internal/<what>/<implementation>: the module's hand-written kernels against the library
// call that could replace them, on the same seeded inputs in the same run. The rows that
// compare answers report the largest difference (counter max_diff: relative for numbers,
// the count that differ for the radius test's booleans).
//   cholesky8: the 8 x 8 normal equations of the homography fit, 1000 systems: choleskySolve
//              (cv::Cholesky since this benchmark; the hand-written solve it replaced is kept
//              here as the reference), Matx::solve(DECOMP_CHOLESKY).
//   sampson:   Sampson distances of 1000 pairs (recog3d::sampson against cv::sampsonDistance).
//   log1p:     ln(1 + x) of 1000 values in [0, 50) (log1pNonNegative, two lanes, against std::log1p).
//   radius:    1000 queries "is a point within 6 px?" against 1000 points (RadiusQuery against
//              the scan it answers for, and cv::flann's kd-tree radiusSearch).
#include <benchmark/benchmark.h>

#include "opencv2/core.hpp"
#include "opencv2/calib3d.hpp"
#include "opencv2/flann.hpp"
#include "../src/geometry.hpp"
#include "../src/damped_cost.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace {

using namespace cv;

const int kCount = 1000;

struct Systems
{
    std::vector<Matx<double, 8, 8> > A;
    std::vector<Vec<double, 8> > b;
    Systems()
    {
        RNG rng(8);
        for (int k = 0; k < kCount; k++)
        {
            Matx<double, 12, 8> J;
            rng.fill(J, RNG::UNIFORM, -1., 1.);
            Vec<double, 8> r;
            rng.fill(r, RNG::UNIFORM, -1., 1.);
            A.push_back(J.t() * J + Matx<double, 8, 8>::eye() * 1e-3);
            b.push_back(r);
        }
    }
};

//! The hand-written Cholesky solve that choleskySolve() was before cv::Cholesky replaced it.
template <int n> bool handWrittenCholesky(const Matx<double, n, n>& A, const Vec<double, n>& b, Vec<double, n>& x)
{
    Matx<double, n, n> L;
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++)
        {
            double s = A(i, j);
            for (int k = 0; k < j; k++)
                s -= L(i, k) * L(j, k);
            if (i == j)
            {
                if (!(s >= std::numeric_limits<double>::epsilon()))
                    return false;
                L(i, i) = std::sqrt(s);
            }
            else
                L(i, j) = s / L(j, j);
        }
    Vec<double, n> y;
    for (int i = 0; i < n; i++)
    {
        double s = b[i];
        for (int k = 0; k < i; k++)
            s -= L(i, k) * y[k];
        y[i] = s / L(i, i);
    }
    for (int i = n - 1; i >= 0; i--)
    {
        double s = y[i];
        for (int k = i + 1; k < n; k++)
            s -= L(k, i) * x[k];
        x[i] = s / L(i, i);
    }
    return true;
}

void choleskyHandWritten(benchmark::State& state)
{
    static const Systems s;
    std::vector<Vec<double, 8> > x(kCount);
    for (auto _ : state)
        for (int k = 0; k < kCount; k++)
        {
            handWrittenCholesky(s.A[k], s.b[k], x[k]);
            benchmark::DoNotOptimize(x[k]);
        }
    double diff = 0;
    for (int k = 0; k < kCount; k++)
    {
        Vec<double, 8> ours;
        recog3d::choleskySolve(s.A[k], s.b[k], ours);
        diff = std::max(diff, cv::norm(x[k] - ours, NORM_INF) / cv::norm(ours, NORM_INF));
    }
    state.counters["max_diff"] = diff;  // relative to choleskySolve
}

void choleskyOurs(benchmark::State& state)
{
    static const Systems s;
    std::vector<Vec<double, 8> > x(kCount);
    for (auto _ : state)
        for (int k = 0; k < kCount; k++)
        {
            recog3d::choleskySolve(s.A[k], s.b[k], x[k]);
            benchmark::DoNotOptimize(x[k]);
        }
    double diff = 0;
    for (int k = 0; k < kCount; k++)
    {
        Vec<double, 8> ours;
        recog3d::choleskySolve(s.A[k], s.b[k], ours);
        diff = std::max(diff, cv::norm(ours - s.A[k].solve(s.b[k], DECOMP_CHOLESKY), NORM_INF) / cv::norm(ours, NORM_INF));
    }
    state.counters["max_diff"] = diff;  // relative
}

void choleskyMatx(benchmark::State& state)
{
    static const Systems s;
    std::vector<Vec<double, 8> > x(kCount);
    for (auto _ : state)
        for (int k = 0; k < kCount; k++)
        {
            x[k] = s.A[k].solve(s.b[k], DECOMP_CHOLESKY);
            benchmark::DoNotOptimize(x[k]);
        }
}

struct Pairs
{
    Matx33d F;
    std::vector<Point2d> a, b;
    Mat a3, b3;  // homogeneous, one point per column, for cv::sampsonDistance
    Pairs()
    {
        RNG rng(9);
        rng.fill(F, RNG::UNIFORM, -1., 1.);
        for (int k = 0; k < kCount; k++)
        {
            a.emplace_back(rng.uniform(0., 640.), rng.uniform(0., 480.));
            b.emplace_back(rng.uniform(0., 640.), rng.uniform(0., 480.));
        }
    }
};

void sampsonOurs(benchmark::State& state)
{
    static const Pairs p;
    std::vector<double> d(kCount);
    // DoNotOptimize() on the data, not on each double: Google Benchmark 1.7's "+m,r" constraint
    // lets GCC overwrite a double it is given with garbage.
    for (auto _ : state)
    {
        for (int k = 0; k < kCount; k++)
            d[k] = recog3d::sampson(p.F, p.a[k], p.b[k]);
        benchmark::DoNotOptimize(d.data());
        benchmark::ClobberMemory();
    }
    // cv::sampsonDistance returns the squared distance.
    double diff = 0;
    const Mat F(p.F);
    for (int k = 0; k < kCount; k++)
    {
        const Mat x1 = (Mat_<double>(3, 1) << p.a[k].x, p.a[k].y, 1.), x2 = (Mat_<double>(3, 1) << p.b[k].x, p.b[k].y, 1.);
        const double ours = recog3d::sampson(p.F, p.a[k], p.b[k]);
        diff = std::max(diff, std::abs(ours - std::sqrt(sampsonDistance(x1, x2, F))) / ours);
    }
    state.counters["max_diff"] = diff;  // relative
}

void sampsonOpenCV(benchmark::State& state)
{
    static const Pairs p;
    const Mat F(p.F);
    std::vector<Mat> x1, x2;
    for (int k = 0; k < kCount; k++)
    {
        x1.push_back((Mat_<double>(3, 1) << p.a[k].x, p.a[k].y, 1.));
        x2.push_back((Mat_<double>(3, 1) << p.b[k].x, p.b[k].y, 1.));
    }
    std::vector<double> d(kCount);
    for (auto _ : state)
    {
        for (int k = 0; k < kCount; k++)
            d[k] = std::sqrt(sampsonDistance(x1[k], x2[k], F));
        benchmark::DoNotOptimize(d.data());
        benchmark::ClobberMemory();
    }
}

std::vector<double> logInputs()
{
    RNG rng(10);
    std::vector<double> v(kCount);
    for (double& x : v)
        x = rng.uniform(0., 50.);
    return v;
}

void log1pOurs(benchmark::State& state)
{
    static const std::vector<double> v = logInputs();
    std::vector<double> out(kCount);
    for (auto _ : state)
    {
#if CV_SIMD128_64F
        for (int k = 0; k + 1 < kCount; k += 2)
        {
            const v_float64x2 r = recog3d::log1pNonNegative<recog3d::PairLanes>(v_load(&v[k]));
            v_store(&out[k], r);
        }
#else
        for (int k = 0; k < kCount; k++)
            out[k] = recog3d::log1pNonNegative<recog3d::ScalarLanes>(v[k]);
#endif
        benchmark::DoNotOptimize(out.data());
    }
    double diff = 0;
    for (int k = 0; k < kCount; k++)
        diff = std::max(diff, std::abs(out[k] - std::log1p(v[k])) / std::log1p(v[k]));
    state.counters["max_diff"] = diff;  // relative
}

void log1pStd(benchmark::State& state)
{
    static const std::vector<double> v = logInputs();
    std::vector<double> out(kCount);
    for (auto _ : state)
    {
        for (int k = 0; k < kCount; k++)
            out[k] = std::log1p(v[k]);
        benchmark::DoNotOptimize(out.data());
    }
}

struct Points
{
    std::vector<Point2d> set, queries;
    Points()
    {
        RNG rng(11);
        for (int k = 0; k < kCount; k++)
        {
            set.emplace_back(rng.uniform(0., 640.), rng.uniform(0., 480.));
            queries.emplace_back(rng.uniform(0., 640.), rng.uniform(0., 480.));
        }
    }
    bool scan(const Point2d& p, double r) const
    {
        for (const Point2d& q : set)
            if ((p - q).dot(p - q) <= r * r)
                return true;
        return false;
    }
};

const double kRadius = 6.;

void radiusGrid(benchmark::State& state)
{
    static const Points p;
    std::vector<char> hit(kCount);
    for (auto _ : state)
    {
        const recog3d::RadiusQuery grid(p.set, kRadius);
        for (int k = 0; k < kCount; k++)
            hit[k] = grid.anyWithin(p.queries[k]);
        benchmark::DoNotOptimize(hit.data());
    }
    int differ = 0;
    for (int k = 0; k < kCount; k++)
        differ += hit[k] != (char)p.scan(p.queries[k], kRadius);
    state.counters["max_diff"] = differ;
}

void radiusScan(benchmark::State& state)
{
    static const Points p;
    std::vector<char> hit(kCount);
    for (auto _ : state)
    {
        for (int k = 0; k < kCount; k++)
            hit[k] = p.scan(p.queries[k], kRadius);
        benchmark::DoNotOptimize(hit.data());
    }
}

void radiusFlann(benchmark::State& state)
{
    static const Points p;
    Mat data((int)p.set.size(), 2, CV_32F), query(1, 2, CV_32F);
    for (int k = 0; k < kCount; k++)
    {
        data.at<float>(k, 0) = (float)p.set[k].x;
        data.at<float>(k, 1) = (float)p.set[k].y;
    }
    std::vector<char> hit(kCount);
    std::vector<int> indices(1);
    std::vector<float> dists(1);
    for (auto _ : state)
    {
        flann::Index index(data, flann::KDTreeIndexParams(1));
        for (int k = 0; k < kCount; k++)
        {
            query.at<float>(0, 0) = (float)p.queries[k].x;
            query.at<float>(0, 1) = (float)p.queries[k].y;
            hit[k] = index.radiusSearch(query, indices, dists, (float)(kRadius * kRadius), 1,
                                        flann::SearchParams(32)) > 0;
        }
        benchmark::DoNotOptimize(hit.data());
    }
    // float coordinates and an approximate search: the count of answers that differ from the scan.
    int differ = 0;
    for (int k = 0; k < kCount; k++)
        differ += hit[k] != (char)p.scan(p.queries[k], kRadius);
    state.counters["max_diff"] = differ;
}

BENCHMARK(choleskyHandWritten)->Name("Internal/cholesky8/hand_written");
BENCHMARK(choleskyOurs)->Name("Internal/cholesky8/recog3d_choleskySolve");
BENCHMARK(choleskyMatx)->Name("Internal/cholesky8/Matx_solve_DECOMP_CHOLESKY");
BENCHMARK(sampsonOurs)->Name("Internal/sampson/recog3d_sampson");
BENCHMARK(sampsonOpenCV)->Name("Internal/sampson/cv_sampsonDistance");
BENCHMARK(log1pOurs)->Name("Internal/log1p/recog3d_log1pNonNegative");
BENCHMARK(log1pStd)->Name("Internal/log1p/std_log1p");
BENCHMARK(radiusGrid)->Name("Internal/radius/recog3d_RadiusQuery");
BENCHMARK(radiusScan)->Name("Internal/radius/scan");
BENCHMARK(radiusFlann)->Name("Internal/radius/cv_flann_radiusSearch");

} // namespace
