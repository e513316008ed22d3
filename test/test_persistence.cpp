// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// What a saved model keeps (the caller's detector, the detector's name and stored
// parameters), and that a model which fails to validate changes nothing.
#include "test_precomp.hpp"

#include <set>
#include <sstream>
#include "test_synthetic.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

//! `text` with the first occurrence (the last when `last`) of `from` replaced by `to`.
String replaced(const String& text, const String& from, const String& to, bool last = false)
{
    const size_t at = last ? text.rfind(from) : text.find(from);
    CV_Assert(at != String::npos);
    return text.substr(0, at) + to + text.substr(at + from.size());
}

Ptr<HoughRecognizer> trainedOn(const Ptr<Feature2D>& features, const Mat& view)
{
    Ptr<HoughRecognizer> rec = HoughRecognizer::create(features);
    rec->addView(view, "view");
    rec->train();
    return rec;
}

// load(path, ORB::create(1500)) used to run ORB with 500 features: the database replaced the
// caller's detector with a default one of the stored name.
TEST(Recog3D_Persistence, load_keeps_the_given_detector_and_refuses_another)
{
    const Mat view = texturedImage(Size(320, 240), 3);
    const String model = modelString(trainedOn(ORB::create(1500), view));
    const Ptr<ORB> orb = ORB::create(1500);
    const Ptr<HoughRecognizer> kept = HoughRecognizer::loadFromString(model, orb);
    EXPECT_EQ(orb.get(), kept->getDatabase()->getFeature2D().get());
    std::vector<Detection> dets;
    kept->recognize(view, dets);
    ASSERT_FALSE(dets.empty());
    EXPECT_EQ("view", dets[0].label);

    // Without a detector: the model's, by its name (ORB stores no parameters in OpenCV 4.6).
    const Ptr<ORB> byName = HoughRecognizer::loadFromString(model)->getDatabase()->getFeature2D().dynamicCast<ORB>();
    ASSERT_TRUE(byName);
    EXPECT_EQ(500, byName->getMaxFeatures());

    // Another detector is refused, with both names in the message.
    try
    {
        HoughRecognizer::loadFromString(model, SIFT::create());
        ADD_FAILURE() << "a SIFT detector for an ORB model was accepted";
    }
    catch (const cv::Exception& e)
    {
        EXPECT_NE(std::string::npos, e.err.find("Feature2D.ORB")) << e.err;
        EXPECT_NE(std::string::npos, e.err.find("Feature2D.SIFT")) << e.err;
    }
    // setFeature2D() counts as given: read() keeps it, and checks it.
    Ptr<ViewDatabase> db = ViewDatabase::create();
    db->setFeature2D(SIFT::create());
    FileStorage in(model, FileStorage::READ | FileStorage::MEMORY);
    EXPECT_THROW(db->read(in.getFirstTopLevelNode()["database"]), cv::Exception);

    // A stored name this module cannot create, with no detector given, is an error too.
    EXPECT_THROW(HoughRecognizer::loadFromString(replaced(model, "Feature2D.ORB", "Feature2D.Unknown")),
                 cv::Exception);
}

// AKAZE is the detector whose Feature2D::write() stores its parameters: a model loaded
// without a detector gets them back.
TEST(Recog3D_Persistence, stored_detector_parameters_are_restored)
{
    const Mat view = texturedImage(Size(320, 240), 4);
    const String model = modelString(trainedOn(AKAZE::create(AKAZE::DESCRIPTOR_MLDB, 0, 3, 0.004f, 3), view));
    const Ptr<AKAZE> back = HoughRecognizer::loadFromString(model)->getDatabase()->getFeature2D().dynamicCast<AKAZE>();
    ASSERT_TRUE(back);
    EXPECT_FLOAT_EQ(0.004f, back->getThreshold());
    EXPECT_EQ(3, back->getNOctaves());
}

// Every read() either succeeds or leaves the object as it was.
TEST(Recog3D_Persistence, failed_read_leaves_the_recognizer_as_it_was)
{
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->setMethod(RECOG3D_HOMOGRAPHY);
    rec->setMaxClusters(50);
    rec->getHough()->setMinVotes(4);
    rec->addView(texturedImage(Size(320, 240), 5), "a");
    rec->addView(texturedImage(Size(320, 240), 6), "b");
    rec->train();
    const Matx33d K = intrinsics(500, Size(320, 240));
    rec->setIntrinsics(K);
    const Mat query = texturedImage(Size(320, 240), 5);
    std::vector<Detection> before;
    rec->recognize(query, before);
    ASSERT_FALSE(before.empty());

    // A valid model of another recognizer, spoiled in one place at a time: the scalars come
    // first in the file, a child in the middle, the database and its last view at the end.
    Ptr<HoughRecognizer> other = HoughRecognizer::create();
    other->setMethod(RECOG3D_LOWE);
    other->getHough()->setMinVotes(3);
    for (int v = 0; v < 3; v++)
        other->addView(texturedImage(Size(200, 150), 40 + v), "other" + std::to_string(v));
    other->train();
    other->setViewIntrinsics(2, K);
    const String good = modelString(other);
    const String spoiled[] = {
        replaced(good, "minVotes: 3", "minVotes: -1"),
        replaced(good, "maxClusters: 200", "maxClusters: 0"),
        replaced(good, "count: ", "count: 1", true),
        replaced(good, "view: 2", "view: 7"),
        replaced(good, "maxRelativeError: ", "maxRelativeError: -"),
    };
    for (size_t k = 0; k < sizeof(spoiled) / sizeof(spoiled[0]); k++)
    {
        FileStorage fs(spoiled[k], FileStorage::READ | FileStorage::MEMORY);
        EXPECT_THROW(rec->read(fs.getFirstTopLevelNode()), cv::Exception) << "spoiled model " << k;
        EXPECT_EQ(RECOG3D_HOMOGRAPHY, rec->getMethod()) << k;
        EXPECT_EQ(50, rec->getMaxClusters()) << k;
        EXPECT_EQ(4, rec->getHough()->getMinVotes()) << k;
        EXPECT_EQ(2, rec->getDatabase()->getNumViews()) << k;
        EXPECT_TRUE(rec->getDatabase()->isTrained()) << k;
        std::vector<Detection> after;
        rec->recognize(query, after);
        ASSERT_EQ(before.size(), after.size()) << k;
        EXPECT_EQ(before[0].label, after[0].label) << k;
        EXPECT_EQ(before[0].numInliers, after[0].numInliers) << k;
    }
    // The unspoiled model reads, and replaces everything, intrinsics included.
    FileStorage fs(good, FileStorage::READ | FileStorage::MEMORY);
    rec->read(fs.getFirstTopLevelNode());
    EXPECT_EQ(RECOG3D_LOWE, rec->getMethod());
    EXPECT_EQ(3, rec->getDatabase()->getNumViews());
    EXPECT_EQ(3, rec->getHough()->getMinVotes());
    EXPECT_EQ(modelString(other), modelString(rec));
}

// Every read() checks what it reads as the setters do: each parameter of each stage, taken
// from the stage's own file (so a parameter added later is covered too), set out of range,
// is refused. Flags (any integer reads as true or false) are the only keys left out.
TEST(Recog3D_Persistence, every_stage_refuses_every_out_of_range_parameter)
{
    const std::vector<Ptr<Algorithm> > stages = { SimilarityHough::create(), AffineHoughVerifier::create(),
                                                  HomographyHoughVerifier::create(),
                                                  TwoPlaneEpipolarConsistency::create() };
    const std::set<String> flags = { "name", "format_version", "secondPlaneSearch", "robustSecondSeed" };
    int refused = 0;
    for (const Ptr<Algorithm>& stage : stages)
    {
        const String good = modelString(stage);
        FileStorage in(good, FileStorage::READ | FileStorage::MEMORY);
        const FileNode node = in[stage->getDefaultName()];
        for (FileNodeIterator it = node.begin(); it != node.end(); ++it)
        {
            const String key = (*it).name();
            if (flags.count(key))
                continue;
            std::ostringstream value;
            value << key << ": ";
            const size_t at = good.find(value.str());
            ASSERT_NE(String::npos, at) << key;
            const size_t end = good.find('\n', at);
            const String spoiled = good.substr(0, at) + value.str() + "-1000000" + good.substr(end);
            FileStorage fs(spoiled, FileStorage::READ | FileStorage::MEMORY);
            EXPECT_THROW(stage->read(fs[stage->getDefaultName()]), cv::Exception)
                << stage->getDefaultName() << "." << key;
            refused++;
        }
        EXPECT_EQ(good, modelString(stage)) << "a refused read changed " << stage->getDefaultName();
    }
    EXPECT_GE(refused, 25);
}

// The stages' own read() has the strong guarantee too: the third value fails, the first two
// do not stick.
TEST(Recog3D_Persistence, failed_stage_read_changes_nothing)
{
    Ptr<SimilarityHough> hough = SimilarityHough::create(30., 2., 0.25, 3);
    const String bad = "%YAML:1.0\nh:\n  name: Recog3D_SimilarityHough\n  format_version: 1\n  orientationBin: 20\n"
                       "  scaleBin: 3\n  locationBin: -1\n";
    FileStorage fs(bad, FileStorage::READ | FileStorage::MEMORY);
    EXPECT_THROW(hough->read(fs["h"]), cv::Exception);
    EXPECT_EQ(30., hough->getOrientationBin());
    EXPECT_EQ(2., hough->getScaleBin());

    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    ver->setMinVisible(25);
    const String badVer = "%YAML:1.0\nv:\n  name: Recog3D_HomographyHoughVerifier\n  format_version: 1\n"
                          "  sigma: 2.5\n  minVisible: -3\n";
    FileStorage fv(badVer, FileStorage::READ | FileStorage::MEMORY);
    EXPECT_THROW(ver->read(fv["v"]), cv::Exception);
    EXPECT_EQ(1.5, ver->getSigma());
    EXPECT_EQ(25, ver->getMinVisible());
    EXPECT_EQ(25, throughFileStorage(ver, HomographyHoughVerifier::create())->getMinVisible());
}

// A model without intrinsics read into a recognizer that had some clears them: the
// model says everything about the recognizer.
TEST(Recog3D_Persistence, read_replaces_earlier_intrinsics)
{
    Ptr<HoughRecognizer> plain = trainedOn(Ptr<Feature2D>(), texturedImage(Size(320, 240), 7));
    Ptr<HoughRecognizer> posed = trainedOn(Ptr<Feature2D>(), texturedImage(Size(320, 240), 7));
    posed->setIntrinsics(intrinsics(500, Size(320, 240)));
    posed->setViewIntrinsics(0, intrinsics(450, Size(320, 240)));
    const String withK = modelString(posed);
    EXPECT_NE(modelString(plain), withK);
    FileStorage fs(modelString(plain), FileStorage::READ | FileStorage::MEMORY);
    posed->read(fs.getFirstTopLevelNode());
    EXPECT_EQ(modelString(plain), modelString(posed));
    // And back: both intrinsics are in the file and come back.
    EXPECT_EQ(withK, modelString(HoughRecognizer::loadFromString(withK)));
}

}} // namespace
