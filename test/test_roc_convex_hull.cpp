// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"

namespace opencv_test { namespace {

// The paper's SLAM ROC points (section 4.1.2), FPR and TPR in percent: the extension
// at (0, 52) and (9, 74), Lowe's method at (0, 19) and (20, 87).
Ptr<RocConvexHull> paperHull()
{
    Ptr<RocConvexHull> h = RocConvexHull::create();
    h->addCurve("extension", { 0., 0.09 }, { 0.52, 0.74 }, { 2., 1. });
    h->addCurve("lowe", { 0., 0.20, 0.30 }, { 0.19, 0.87, 0.88 }, { 30., 10., 5. });
    return h;
}

TEST(Recog3D_RocConvexHull, paper_slopes)
{
    const std::vector<RocPoint> hull = paperHull()->hull();
    ASSERT_EQ(4u, hull.size());
    EXPECT_EQ(0.0, hull[0].fpr);
    EXPECT_EQ(0.52, hull[0].tpr);
    EXPECT_EQ("extension", hull[1].classifier);
    EXPECT_EQ("lowe", hull[2].classifier);
    EXPECT_EQ(1.0, hull[3].fpr);
    // Section 4.1.2: (74 - 52) / (9 - 0) = 2.4 and (87 - 74) / (20 - 9) = 1.2.
    EXPECT_NEAR(22. / 9., (hull[1].tpr - hull[0].tpr) / (hull[1].fpr - hull[0].fpr), 1e-12);
    EXPECT_NEAR(13. / 11., (hull[2].tpr - hull[1].tpr) / (hull[2].fpr - hull[1].fpr), 1e-12);
}

TEST(Recog3D_RocConvexHull, optimal_point_by_iso_performance_slope)
{
    Ptr<RocConvexHull> h = paperHull();
    // m >= 2.4: the extension at FPR 0.
    RocOperatingPoint op = h->optimalPoint(3.0);
    EXPECT_EQ("extension", op.first.classifier);
    EXPECT_EQ(0.0, op.fpr);
    EXPECT_EQ(2., op.first.threshold);
    EXPECT_EQ(1.0, op.weightFirst);
    // Between 1.2 and 2.4: the vertex at (9, 74).
    op = h->optimalPoint(2.0);
    EXPECT_EQ(0.09, op.fpr);
    // Below 1.2: Lowe's method at (20, 87).
    op = h->optimalPoint(1.0);
    EXPECT_EQ("lowe", op.first.classifier);
    EXPECT_EQ(0.20, op.fpr);
    // Exactly an edge's slope: both ends are optimal; the midpoint mixture is returned.
    op = h->optimalPoint(22. / 9.);
    EXPECT_EQ(0.5, op.weightFirst);
    EXPECT_NEAR(0.045, op.fpr, 1e-12);
    // Eq. 8.
    EXPECT_DOUBLE_EQ(2.4, RocConvexHull::isoPerformanceSlope(1.2, 1., 2., 1.));
    EXPECT_THROW(RocConvexHull::isoPerformanceSlope(1, 0, 1, 1), cv::Exception);
}

TEST(Recog3D_RocConvexHull, mixture_at_target_fpr_and_seeded_draw)
{
    Ptr<RocConvexHull> h = paperHull();
    const RocOperatingPoint op = h->pointAtFpr(0.15);
    EXPECT_EQ("extension", op.first.classifier);
    EXPECT_EQ("lowe", op.second.classifier);
    // Distance of 0.15 from 0.20 over the edge width 0.11: weight of the (9, 74) vertex.
    EXPECT_NEAR(5. / 11., op.weightFirst, 1e-12);
    EXPECT_NEAR(5. / 11. * 0.74 + 6. / 11. * 0.87, op.tpr, 1e-12);
    RNG rng(12345);
    int first = 0;
    for (int i = 0; i < 20000; i++)
        first += RocConvexHull::draw(op, rng).classifier == "extension";
    EXPECT_NEAR(5. / 11., first / 20000., 0.01);
    RNG a(777), b(777);
    for (int i = 0; i < 100; i++)
        ASSERT_EQ(RocConvexHull::draw(op, a).classifier, RocConvexHull::draw(op, b).classifier);
    // choose(): the same rule on a caller's uniform number (the Python binding's draw).
    EXPECT_EQ("extension", RocConvexHull::choose(op, 0.).classifier);
    EXPECT_EQ("extension", RocConvexHull::choose(op, 5. / 11. - 1e-9).classifier);
    EXPECT_EQ("lowe", RocConvexHull::choose(op, 5. / 11. + 1e-9).classifier);
    EXPECT_THROW(RocConvexHull::choose(op, 1.), cv::Exception);
    EXPECT_THROW(RocConvexHull::choose(op, std::numeric_limits<double>::quiet_NaN()), cv::Exception);
}

TEST(Recog3D_RocConvexHull, dominated_and_bad_points)
{
    Ptr<RocConvexHull> h = RocConvexHull::create();
    h->addPoint("a", 0.5, 0.5);  // on the diagonal: never on the hull
    h->addPoint("b", 0.2, 0.1);  // below the diagonal
    const std::vector<RocPoint> hull = h->hull();
    ASSERT_EQ(2u, hull.size());
    EXPECT_EQ("never", hull[0].classifier);
    EXPECT_EQ("always", hull[1].classifier);
    EXPECT_THROW(h->addPoint("x", 1.5, 0.5), cv::Exception);
    EXPECT_THROW(h->addCurve("x", { 0.1 }, { 0.2, 0.3 }, { 1. }), cv::Exception);
}

}} // namespace
