// Helpers of the evaluation tools beside those of the samples: CSV and JSON output,
// and files that report a failed write.
#ifndef RECOG3D_TOOL_COMMON_HPP
#define RECOG3D_TOOL_COMMON_HPP

#include "../samples/sample_common.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace recog3d_samples {

//! Bytes allocated on the heap and in use (glibc's mallinfo2), or -1 where it is missing.
inline double heapInUse()
{
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
    const struct mallinfo2 mi = mallinfo2();
    return (double)(mi.uordblks + mi.hblkhd);
#else
    return -1;
#endif
}

//! A CSV cell, quoted when it holds a comma or a quote.
inline std::string csvField(const std::string& s)
{
    if (s.find_first_of(",\"\n") == std::string::npos)
        return s;
    std::string o = "\"";
    for (char c : s)
        o += c == '"' ? std::string("\"\"") : std::string(1, c);
    return o + "\"";
}

inline std::string jsonString(const std::string& s)
{
    return "\"" + jsonEscape(s) + "\"";
}

//! A JSON number, or null for NaN / infinity.
inline std::string jsonNumber(double v)
{
    if (!std::isfinite(v))
        return "null";
    std::ostringstream o;
    o.precision(6);
    o << v;
    return o.str();
}

//! Closes `out`, a stream written to `path`; throws a cv::Exception naming it when a write failed.
inline void closeWritten(std::ofstream& out, const std::string& path)
{
    out.close();
    if (!out)
        CV_Error(cv::Error::StsError, "cannot write " + path);
}

} // namespace recog3d_samples

#endif
