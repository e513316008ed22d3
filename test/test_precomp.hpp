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

//! `from` written to an in-memory YAML file and read back into `into`, which is returned.
template <typename T> inline cv::Ptr<T> throughFileStorage(const cv::Ptr<T>& from, const cv::Ptr<T>& into)
{
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    from->write(fs);
    cv::FileStorage in(fs.releaseAndGetString(), cv::FileStorage::READ | cv::FileStorage::MEMORY);
    into->read(in.root());
    return into;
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
