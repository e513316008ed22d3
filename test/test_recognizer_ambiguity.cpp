// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer: sibling products: shared artwork and the object-level ratio test.
#include "test_precomp.hpp"
#include "test_recognizer_scenes.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

/** Sibling packages: halves of blurred noise, side by side (the left half of one and the right
half of another). */
Mat package(const Mat& left, const Mat& right)
{
    Mat p;
    hconcat(left, right, p);
    return p;
}

// Two siblings in the database share their logo (the left half) and differ in their text.
// A query of one is recognized with its own label. A query of a third sibling, whose logo is
// the only thing it shares with the database, is scored below that true detection, on a few
// percent of its inliers: the logo's matches tie between the two views and fail the ratio
// test against the nearest other label (the few that pass sit by the seam, where the
// siblings' descriptors differ). The same with the training-side ratio test
// (ViewDatabase::setDistinctiveness), which is stored with the model.
TEST(Recog3D_HoughRecognizer, siblings_sharing_a_logo)
{
    const Mat logo = noiseImage(Size(120, 180), 71);
    const Mat a = package(logo, noiseImage(Size(120, 180), 72)), b = package(logo, noiseImage(Size(120, 180), 73));
    const Mat c = package(logo, noiseImage(Size(120, 180), 74));
    const Matx33d pose(0.9, 0.1, 200, -0.05, 0.95, 150, 0, 0, 1);  // affine: Lowe's model fits it exactly
    for (int method : { RECOG3D_LOWE, RECOG3D_COMBINED })
        for (double distinctiveness : { 0., 0.8 })
        {
            SCOPED_TRACE(cv::format("method %d, distinctiveness %g", method, distinctiveness));
            Ptr<HoughRecognizer> rec = HoughRecognizer::create();
            rec->setMethod(method);
            rec->getDatabase()->setDistinctiveness(distinctiveness);
            rec->addView(a, "A");
            rec->addView(b, "B");
            rec->train();
            Mat queryA = texturedImage(Size(640, 480), 75);
            pasteWarped(queryA, a, pose);
            std::vector<Detection> dets;
            rec->recognize(queryA, dets);
            ASSERT_FALSE(dets.empty());
            const Detection truth = dets[0];
            EXPECT_EQ("A", truth.label);
            EXPECT_LT(maxCornerDistance(truth.transform, pose, a.size()), 2.);
            Mat queryC = texturedImage(Size(640, 480), 75);
            pasteWarped(queryC, c, pose);
            rec->recognize(queryC, dets);
            // With the training-side test the logo's keypoints, which both database siblings hold,
            // match nothing: the third sibling gets no detection at all.
            if (distinctiveness > 0)
                EXPECT_TRUE(dets.empty());
            for (const Detection& d : dets)
            {
                std::cout << "third sibling, method " << method << ", distinctiveness " << distinctiveness << ": "
                          << d.label << ", " << d.numInliers << " inliers, score " << d.score
                          << " (the true package: " << truth.numInliers << ", " << truth.score << ")" << std::endl;
                EXPECT_LT(d.score, truth.score);
                EXPECT_LT(d.numInliers, 0.05 * truth.numInliers);
            }
            if (distinctiveness > 0)
            {
                // The training-side ratio is stored with the model, and the loaded model finds the same.
                Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(modelString(rec));
                EXPECT_EQ(distinctiveness, back->getDatabase()->getDistinctiveness());
                for (const Mat& query : { queryA, queryC })
                {
                    std::vector<Detection> expected, again;
                    rec->recognize(query, expected);
                    back->recognize(query, again);
                    expectSameDetections(expected, again, "distinctiveness, loaded");
                }
            }
        }
}

// A chimera of two siblings (the left half of A, the right half of B) is explained by both
// views, in the same place, on about as many inliers: without the object-level ratio test
// both labels are returned, with it (0.8) the region gets none. The true package keeps its
// label with the test on.
TEST(Recog3D_HoughRecognizer, object_level_ratio_test_leaves_a_contested_region_unlabelled)
{
    const Mat p = noiseImage(Size(120, 180), 81), q = noiseImage(Size(120, 180), 82);
    const Mat r = noiseImage(Size(120, 180), 83), s = noiseImage(Size(120, 180), 84);
    const Matx33d pose(0.9, 0.1, 200, -0.05, 0.95, 150, 2e-4, 1e-4, 1);
    Mat chimera = texturedImage(Size(640, 480), 85), genuine = chimera.clone();
    pasteWarped(chimera, package(p, s), pose);
    pasteWarped(genuine, package(p, q), pose);
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    EXPECT_EQ(0., rec->getAmbiguityRatio());
    rec->addView(package(p, q), "A");
    rec->addView(package(r, s), "B");
    rec->train();
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_COMBINED })
    {
        rec->setMethod(method);
        rec->setAmbiguityRatio(0.);
        std::vector<Detection> dets;
        rec->recognize(chimera, dets);
        ASSERT_EQ(2u, dets.size()) << "method " << method;
        EXPECT_NE(dets[0].label, dets[1].label) << "method " << method;
        const int weaker = std::min(dets[0].numInliers, dets[1].numInliers);
        const int stronger = std::max(dets[0].numInliers, dets[1].numInliers);
        std::cout << "chimera, method " << method << ": " << dets[0].label << " " << dets[0].numInliers << ", "
                  << dets[1].label << " " << dets[1].numInliers << " inliers" << std::endl;
        ASSERT_GE(weaker, 0.8 * stronger) << "the two halves must be about as strong";
        rec->setAmbiguityRatio(0.8);
        rec->recognize(chimera, dets);
        EXPECT_TRUE(dets.empty()) << "method " << method;
        rec->recognize(genuine, dets);
        ASSERT_EQ(1u, dets.size()) << "method " << method;
        EXPECT_EQ("A", dets[0].label) << "method " << method;
        // At ratio 1 only a tie is ambiguous: the stronger half keeps its label, the weaker goes.
        std::vector<Detection> all;
        rec->setAmbiguityRatio(0.);
        rec->recognize(chimera, all);
        rec->setAmbiguityRatio(1.);
        rec->recognize(chimera, dets);
        if (weaker < stronger)
        {
            ASSERT_EQ(1u, dets.size()) << "method " << method;
            EXPECT_EQ(all[0].numInliers > all[1].numInliers ? all[0].label : all[1].label, dets[0].label);
        }
        else
            EXPECT_TRUE(dets.empty()) << "method " << method;
    }
    EXPECT_THROW(rec->setAmbiguityRatio(-0.1), cv::Exception);
    EXPECT_THROW(rec->setAmbiguityRatio(1.5), cv::Exception);
    EXPECT_THROW(rec->setAmbiguityRatio(std::numeric_limits<double>::quiet_NaN()), cv::Exception);

    // The ratio is stored with the model; a format-3 model (without it) loads with the test off.
    rec->setAmbiguityRatio(0.8);
    const std::string model = modelString(rec);
    EXPECT_EQ(0.8, HoughRecognizer::loadFromString(model)->getAmbiguityRatio());
    EXPECT_EQ(0., HoughRecognizer::loadFromString(olderModel(model, 3, "ambiguityRatio"))->getAmbiguityRatio());
}

}} // namespace
