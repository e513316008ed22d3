// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer: saving and loading a recognizer: exact round trips, calibration and geometry kept.
#include "test_precomp.hpp"
#include "test_recognizer_scenes.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

TEST(Recog3D_HoughRecognizer, persistence_round_trip_is_exact)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->setMethod(RECOG3D_HOMOGRAPHY);
    rec->getHomographyVerifier()->setInlierThreshold(2.5);
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    std::vector<Detection> expected;
    rec->recognize(scene, expected);
    ASSERT_FALSE(expected.empty());
    for (const char* ext : { ".yml", ".json", ".xml", ".yml.gz", ".json.gz", ".xml.gz" })
    {
        const std::string path = cv::tempfile(ext);
        rec->save(path);
        for (int loader = 0; loader < 2; loader++)
        {
            Ptr<HoughRecognizer> back =
                loader == 0 ? Algorithm::load<HoughRecognizer>(path) : HoughRecognizer::load(path);
            ASSERT_TRUE(back) << ext;
            EXPECT_EQ(RECOG3D_HOMOGRAPHY, back->getMethod());
            EXPECT_EQ(2.5, back->getHomographyVerifier()->getInlierThreshold());
            std::vector<Detection> got;
            back->recognize(scene, got);
            expectSameDetections(expected, got, std::string(ext) + (loader ? " load()" : " Algorithm::load()"));
        }
        removeModel(path);
    }
}

TEST(Recog3D_HoughRecognizer, calibration_survives_save_and_load)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = boxRecognizer(boxPath);
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    const RocOperatingPoint op = rec->calibrate(std::vector<Mat>{ scene, Mat(scene.size(), CV_8U, Scalar(128)) },
                                                { "box", "" }, 1.);
    EXPECT_EQ(1., op.tpr);
    const double threshold = rec->getOperatingThreshold();
    EXPECT_GT(threshold, 0.);
    EXPECT_EQ(RECOG3D_COMBINED, rec->getMethod());
    std::vector<Detection> expected;
    rec->recognize(scene, expected);
    ASSERT_FALSE(expected.empty());
    // No candidate below the box's: the threshold is the box's score, nothing below what was seen.
    EXPECT_EQ(expected[0].score, threshold);

    const std::string model = modelString(rec);
    Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(model);
    EXPECT_EQ(threshold, back->getOperatingThreshold());
    EXPECT_EQ(RECOG3D_COMBINED, back->getMethod());
    std::vector<Detection> got;
    back->recognize(scene, got);
    expectSameDetections(expected, got, "combined, calibrated");

    // A format-1 model (before RECOG3D_COMBINED) still loads, with the default threshold.
    Ptr<HoughRecognizer> old = HoughRecognizer::loadFromString(olderModel(model, 1, "operatingThreshold"));
    EXPECT_EQ(0., old->getOperatingThreshold());
    // A file from a newer build is refused, not misread.
    EXPECT_THROW(HoughRecognizer::loadFromString(olderModel(model, 9, "")), cv::Exception);
}

//! SIFT whose write() throws on demand: a save that fails part-way through the model.
class FailingWriteSift : public Feature2D
{
public:
    bool fail = false;
    void detectAndCompute(InputArray image, InputArray mask, std::vector<KeyPoint>& keypoints,
                          OutputArray descriptors, bool useProvided) CV_OVERRIDE
    {
        sift_->detectAndCompute(image, mask, keypoints, descriptors, useProvided);
    }
    int descriptorSize() const CV_OVERRIDE { return sift_->descriptorSize(); }
    int descriptorType() const CV_OVERRIDE { return sift_->descriptorType(); }
    int defaultNorm() const CV_OVERRIDE { return sift_->defaultNorm(); }
    String getDefaultName() const CV_OVERRIDE { return sift_->getDefaultName(); }
    void write(FileStorage&) const CV_OVERRIDE
    {
        if (fail)
            CV_Error(Error::StsError, "write failed");
    }

private:
    Ptr<SIFT> sift_ = SIFT::create();
};

std::vector<String> filesNamed(const String& dir, const String& name)
{
    std::vector<String> found;
    glob(dir + "/*" + name, found, false);
    return found;
}

// save() replaces a model only once the new one is written and reads back: a save that fails
// part-way, or cannot replace the target, throws and leaves the previous model loadable.
TEST(Recog3D_HoughRecognizer, failed_save_leaves_the_previous_model)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    const Ptr<FailingWriteSift> sift = makePtr<FailingWriteSift>();
    Ptr<HoughRecognizer> rec = HoughRecognizer::create(sift);
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    const std::string path = cv::tempfile(".yml.gz");
    const size_t slash = path.find_last_of('/');
    const String dir = path.substr(0, slash), name = path.substr(slash + 1);
    rec->save(path);
    ASSERT_EQ(1, HoughRecognizer::load(path)->getDatabase()->getNumViews());
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "second box");
    sift->fail = true;
    EXPECT_THROW(rec->save(path), cv::Exception);
    EXPECT_EQ(1, HoughRecognizer::load(path)->getDatabase()->getNumViews()) << "the previous model";
    EXPECT_EQ(1u, filesNamed(dir, name).size()) << "no partial file left";
    sift->fail = false;
    rec->save(path);
    EXPECT_EQ(2, HoughRecognizer::load(path)->getDatabase()->getNumViews());
    removeModel(path);
    // A target that cannot be replaced (a directory), and a directory that does not exist.
    EXPECT_THROW(rec->save(dir), cv::Exception);
    EXPECT_THROW(rec->save(dir + "/no such directory/model.yml"), cv::Exception);
    EXPECT_THROW(rec->save(dir + "/"), cv::Exception);
    EXPECT_TRUE(filesNamed(dir, name).empty());
}

// A whole model round trip: both 3D methods, global and per-view K, a parameter off its
// default in every stage, a detector off its defaults (which the caller passes back: SIFT
// stores no parameters). The detections are the same bit for bit, F and pose included.
TEST(Recog3D_HoughRecognizer, full_model_round_trip_keeps_geometry_and_pose)
{
    const BoxPair box;
    for (int method : { RECOG3D_HOMOGRAPHY_3D, RECOG3D_COMBINED })
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create(SIFT::create(0, 4, 0.035));
        rec->setMethod(method);
        rec->setMaxClusters(150);
        rec->getDatabase()->setRatio(0.78);
        rec->getHough()->setMaxBinsPerView(150000);
        rec->getAffineVerifier()->setMaxIterations(12);
        rec->getHomographyVerifier()->setAcceptFraction(0.95);
        rec->getHomographyVerifier()->setRestartSupport(45);
        rec->getTwoPlane()->setMaskRadius(rec->getTwoPlane()->getMaskRadius() + 1);
        rec->addView(box.view.image, "box");
        rec->addView(texturedImage(Size(320, 240), 12), "texture");
        rec->train();
        rec->setIntrinsics(box.K);
        rec->setViewIntrinsics(0, box.K);
        std::vector<Detection> expected;
        rec->recognize(box.query.image, expected);
        ASSERT_FALSE(expected.empty());
        ASSERT_TRUE(expected[0].has3D);
        ASSERT_TRUE(expected[0].geometry.hasPose);
        const std::string path = cv::tempfile(".yml.gz");
        rec->save(path);
        const Ptr<HoughRecognizer> back = HoughRecognizer::load(path, SIFT::create(0, 4, 0.035));
        removeModel(path);
        EXPECT_EQ(0.78, back->getDatabase()->getRatio());
        EXPECT_EQ(150000, back->getHough()->getMaxBinsPerView());
        EXPECT_EQ(12, back->getAffineVerifier()->getMaxIterations());
        EXPECT_EQ(45, back->getHomographyVerifier()->getRestartSupport());
        std::vector<Detection> got;
        back->recognize(box.query.image, got);
        expectSameDetections(expected, got, "method " + std::to_string(method));
        // The per-view K alone gives the pose too (the query's K is the view's then).
        Ptr<HoughRecognizer> viewOnly = HoughRecognizer::create(SIFT::create(0, 4, 0.035));
        viewOnly->setMethod(method);
        viewOnly->getHomographyVerifier()->setAcceptFraction(0.95);
        viewOnly->addView(box.view.image, "box");
        viewOnly->train();
        viewOnly->setViewIntrinsics(0, box.K);
        const std::string viewOnlyPath = cv::tempfile(".yml");
        viewOnly->save(viewOnlyPath);
        got.clear();
        HoughRecognizer::load(viewOnlyPath, SIFT::create(0, 4, 0.035))->recognize(box.query.image, got);
        removeModel(viewOnlyPath);
        ASSERT_FALSE(got.empty());
        EXPECT_TRUE(got[0].geometry.hasPose) << "method " << method;
    }
}

}} // namespace
