// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The same tests build against opencv_ts inside an OpenCV source build and
// against plain GoogleTest standalone (RECOG3D_STANDALONE_TESTS).
#ifndef OPENCV_RECOG3D_TEST_PRECOMP_HPP
#define OPENCV_RECOG3D_TEST_PRECOMP_HPP

#include "opencv2/recog3d.hpp"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "opencv2/calib3d.hpp"

#ifdef RECOG3D_STANDALONE_TESTS
#include <gtest/gtest.h>
#define CV_TEST_MAIN(resourcesubdir)                                                                                   \
    int main(int argc, char** argv)                                                                                    \
    {                                                                                                                  \
        ::testing::InitGoogleTest(&argc, argv);                                                                        \
        return RUN_ALL_TESTS();                                                                                        \
    }
namespace opencv_test {
using namespace cv;
}
#else
#include "opencv2/ts.hpp"
#endif

#include <cstdlib>
#include <fstream>
#include <string>

namespace opencv_test {
namespace recog3d_test {

/** True when $RECOG3D_REQUIRE_TEST_DATA is set and not "0" (scripts/test.sh and CI set it):
what the setup installs must be there, and a test that would skip for want of it fails. */
inline bool skipsFail()
{
    const char* v = std::getenv("RECOG3D_REQUIRE_TEST_DATA");
    return v && *v && std::string(v) != "0";
}

/** Path of an image of Debian's opencv-doc package (or $RECOG3D_TEST_DATA). The
tests that need one skip when it is absent (fail under skipsFail()); the README's setup
installs it. */
inline std::string docImage(const std::string& name)
{
    const char* env = std::getenv("RECOG3D_TEST_DATA");
    const std::string dirs[] = { env ? std::string(env) : std::string(), "/usr/share/doc/opencv-doc/examples/data" };
    for (const std::string& d : dirs)
    {
        if (d.empty())
            continue;
        const std::string p = d + "/" + name;
        if (std::ifstream(p).good())
            return p;
    }
    return std::string();
}

/** Sets the FAISS index `description` on `db` and returns true; in a build without FAISS checks
that it is refused as documented (StsNotImplemented, the default index kept and still settable)
and returns false. */
inline bool setFaissIndex(cv::ViewDatabase& db, const cv::String& description)
{
    try
    {
        db.setIndex(description);
        return true;
    }
    catch (const cv::Exception& e)
    {
        EXPECT_EQ(cv::Error::StsNotImplemented, e.code);
        EXPECT_EQ("", db.getIndex());
        db.setIndex("");
        return false;
    }
}

/** The model file that Algorithm::save() would write, as YAML text: a recognizer's views and
index inside it (HoughRecognizer::save() puts them in a data file beside the model). */
inline std::string modelString(const cv::Ptr<cv::Algorithm>& a)
{
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << a->getDefaultName() << "{";
    a->write(fs);
    fs << "}";
    return fs.releaseAndGetString();
}

//! What from->write() stores, as in-memory YAML text.
template <typename T> inline std::string yamlOf(const cv::Ptr<T>& from)
{
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    from->write(fs);
    return fs.releaseAndGetString();
}

//! `text` (YAML from yamlOf()) read into `into`, which is returned.
template <typename T> inline cv::Ptr<T> readYaml(const std::string& text, const cv::Ptr<T>& into)
{
    cv::FileStorage in(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    into->read(in.root());
    return into;
}

//! `from` written to an in-memory YAML file and read back into `into`, which is returned.
template <typename T> inline cv::Ptr<T> throughFileStorage(const cv::Ptr<T>& from, const cv::Ptr<T>& into)
{
    return readYaml(yamlOf(from), into);
}

/** `text` (a saved model) as an older build wrote it: its first format version set to
`version`, and the line of `key` (a value that version lacks; empty: none) removed. */
inline std::string olderFormat(std::string text, int version, const std::string& key)
{
    const size_t at = text.find("format_version: ");
    CV_Assert(at != std::string::npos);
    const size_t end = text.find('\n', at);
    text.replace(at, end - at, cv::format("format_version: %d", version));
    if (!key.empty())
    {
        const size_t k = text.find(key + ":");
        CV_Assert(k != std::string::npos);
        const size_t line = text.rfind('\n', k) + 1;
        text.erase(line, text.find('\n', k) - line + 1);
    }
    return text;
}

} // namespace recog3d_test
} // namespace opencv_test

#ifdef RECOG3D_STANDALONE_TESTS
#define RECOG3D_SKIP(message) GTEST_SKIP() << (message)
#else
// opencv_ts bundles a GoogleTest without GTEST_SKIP; it skips through this exception.
#define RECOG3D_SKIP(message) throw ::cvtest::SkipTestException(message)
#endif

//! Skips the test, or fails it when skips must not pass (skipsFail()).
#define RECOG3D_SKIP_UNLESS_REQUIRED(message)                                                                          \
    do                                                                                                                 \
    {                                                                                                                  \
        if (::opencv_test::recog3d_test::skipsFail())                                                                  \
            FAIL() << (message) << " (RECOG3D_REQUIRE_TEST_DATA is set: the setup installs it)";                       \
        RECOG3D_SKIP(message);                                                                                         \
    } while (0)

#define RECOG3D_REQUIRE_IMAGE(var, name)                                                                               \
    const std::string var = ::opencv_test::recog3d_test::docImage(name);                                               \
    if (var.empty())                                                                                                   \
        RECOG3D_SKIP_UNLESS_REQUIRED(std::string(name) + " not found: install opencv-doc or set RECOG3D_TEST_DATA");

#endif
