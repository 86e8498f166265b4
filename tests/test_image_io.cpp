// PGM, Y4M and PNG files, and the debug drawing primitives.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include "teleaid/image/draw.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/image/png_writer.hpp"
#include "teleaid/image/rgb_image.hpp"
#include "teleaid/image/y4m.hpp"

namespace teleaid {
namespace {

std::string temp_path(const std::string& name) {
    return ::testing::TempDir() + "teleaid_io_" + std::to_string(::getpid()) + "_" + name;
}

void write_file(const std::string& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    ASSERT_TRUE(out.good()) << path;
}

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool file_exists(const std::string& path) { return ::access(path.c_str(), F_OK) == 0; }

bool contains(const std::string& haystack, const std::string& needle) {
    return haystack.find(needle) != std::string::npos;
}

Image pattern_image(int w, int h, int seed) {
    Image img(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) img.at(x, y) = static_cast<std::uint8_t>((x * 31 + y * 17 + seed * 7) & 0xFF);
    return img;
}

// ---------------------------------------------------------------- PGM

TEST(Pgm, WriteThenReadRoundTrips) {
    const std::string path = temp_path("round.pgm");
    const Image img = pattern_image(7, 5, 1);
    ASSERT_TRUE(write_pgm(path, img.view()).ok());
    EXPECT_FALSE(file_exists(path + ".tmp." + std::to_string(::getpid()))) << "temporary file left behind";
    EXPECT_EQ(read_file(path).substr(0, 11), "P5\n7 5\n255\n");
    auto back = read_pgm(path);
    ASSERT_TRUE(back.ok()) << back.message();
    ASSERT_EQ(back->width(), 7);
    ASSERT_EQ(back->height(), 5);
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 7; ++x) EXPECT_EQ(back->at(x, y), img.at(x, y)) << x << "," << y;
    std::remove(path.c_str());
}

TEST(Pgm, WriteHonoursStride) {
    const std::string path = temp_path("stride.pgm");
    const Image big = pattern_image(10, 4, 2);
    const ImageView window = big.view().crop(3, 1, 4, 2);  // stride 10, width 4
    ASSERT_TRUE(write_pgm(path, window).ok());
    auto back = read_pgm(path);
    ASSERT_TRUE(back.ok()) << back.message();
    ASSERT_EQ(back->width(), 4);
    ASSERT_EQ(back->height(), 2);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x) EXPECT_EQ(back->at(x, y), big.at(x + 3, y + 1));
    std::remove(path.c_str());
}

TEST(Pgm, ParsesCommentsAndAnyWhitespaceInHeader) {
    const std::string bytes = std::string("P5\n# made by hand\n3 # width\n\t2\r\n# maxval next\n255\n") +
                              std::string("\x01\x02\x03\x04\x05\x06", 6);
    auto img = parse_pgm(bytes, "c.pgm");
    ASSERT_TRUE(img.ok()) << img.message();
    EXPECT_EQ(img->width(), 3);
    EXPECT_EQ(img->height(), 2);
    EXPECT_EQ(img->at(0, 0), 1);
    EXPECT_EQ(img->at(2, 1), 6);
}

TEST(Pgm, PixelValueAfterSingleWhitespaceMayLookLikeWhitespace) {
    // The raster starts right after one whitespace byte, even if it begins with '\n' or '#'.
    const std::string bytes = std::string("P5 2 1 255\n") + std::string("\n#", 2);
    auto img = parse_pgm(bytes, "w.pgm");
    ASSERT_TRUE(img.ok()) << img.message();
    EXPECT_EQ(img->at(0, 0), '\n');
    EXPECT_EQ(img->at(1, 0), '#');
}

TEST(Pgm, SmallMaxvalAcceptedAsStored) {
    auto img = parse_pgm(std::string("P5 2 1 100\n") + std::string("\x05\x64", 2), "m.pgm");
    ASSERT_TRUE(img.ok()) << img.message();
    EXPECT_EQ(img->at(0, 0), 5);
    EXPECT_EQ(img->at(1, 0), 100);
}

TEST(Pgm, SixteenBitRefused) {
    auto img = parse_pgm(std::string("P5 2 1 65535\n") + std::string(4, '\0'), "deep.pgm");
    ASSERT_FALSE(img.ok());
    EXPECT_TRUE(contains(img.message(), "deep.pgm")) << img.message();
    EXPECT_TRUE(contains(img.message(), "16-bit PGM not supported")) << img.message();
}

TEST(Pgm, ZeroMaxvalRefused) {
    auto img = parse_pgm(std::string("P5 2 1 0\n") + std::string(2, '\0'), "z.pgm");
    ASSERT_FALSE(img.ok());
    EXPECT_TRUE(contains(img.message(), "maxval")) << img.message();
}

TEST(Pgm, TruncatedPixelsReported) {
    auto img = parse_pgm(std::string("P5 4 4 255\n") + std::string(10, 'x'), "t.pgm");
    ASSERT_FALSE(img.ok());
    EXPECT_EQ(img.message(), "t.pgm: truncated: expected 16 bytes of pixels, got 10");
}

TEST(Pgm, TrailingBytesIgnored) {
    auto img = parse_pgm(std::string("P5 2 2 255\n") + std::string("abcdEXTRA"), "x.pgm");
    ASSERT_TRUE(img.ok()) << img.message();
    EXPECT_EQ(img->at(1, 1), 'd');
}

TEST(Pgm, OversizedDimensionsRefusedBeforeAllocating) {
    auto img = parse_pgm("P5 100000 100000 255\n", "huge.pgm");
    ASSERT_FALSE(img.ok());
    EXPECT_TRUE(contains(img.message(), "huge.pgm")) << img.message();
    EXPECT_TRUE(contains(img.message(), "too large")) << img.message();
    // Two sides each in range whose product is not (found by fuzz_pgm: signed overflow, UBSan).
    auto product = parse_pgm(std::string("P5\n99999999999 99999999\n255\n", 28) + std::string(1, '\0'), "product.pgm");
    ASSERT_FALSE(product.ok());
    EXPECT_TRUE(contains(product.message(), "too large")) << product.message();
    // Digits beyond any integer type must not overflow.
    auto img2 = parse_pgm("P5 999999999999999999999999 1 255\n", "overflow.pgm");
    ASSERT_FALSE(img2.ok());
    EXPECT_TRUE(contains(img2.message(), "overflow.pgm")) << img2.message();
}

TEST(Pgm, ZeroSizeRefused) {
    auto img = parse_pgm("P5 0 4 255\n", "zero.pgm");
    ASSERT_FALSE(img.ok());
    EXPECT_TRUE(contains(img.message(), "zero.pgm")) << img.message();
}

TEST(Pgm, GarbageMagicRefused) {
    auto gif = parse_pgm("GIF89a\x01\x02", "pic.gif");
    ASSERT_FALSE(gif.ok());
    EXPECT_TRUE(contains(gif.message(), "pic.gif")) << gif.message();
    EXPECT_TRUE(contains(gif.message(), "P5")) << gif.message();
    auto ascii = parse_pgm("P2 2 1 255\n0 0\n", "a.pgm");
    ASSERT_FALSE(ascii.ok());
    EXPECT_TRUE(contains(ascii.message(), "P2")) << ascii.message();
    auto glued = parse_pgm("P52 1 255\nab", "g.pgm");  // no whitespace after the magic
    EXPECT_FALSE(glued.ok());
    auto no_maxval = parse_pgm("P5 2 1", "n.pgm");
    ASSERT_FALSE(no_maxval.ok());
    EXPECT_TRUE(contains(no_maxval.message(), "maxval")) << no_maxval.message();
}

TEST(Pgm, EmptyAndMissingFilesNamed) {
    const std::string empty = temp_path("empty.pgm");
    write_file(empty, "");
    auto e = read_pgm(empty);
    ASSERT_FALSE(e.ok());
    EXPECT_TRUE(contains(e.message(), empty)) << e.message();
    EXPECT_TRUE(contains(e.message(), "empty")) << e.message();
    std::remove(empty.c_str());

    const std::string missing = temp_path("no_such.pgm");
    auto m = read_pgm(missing);
    ASSERT_FALSE(m.ok());
    EXPECT_TRUE(contains(m.message(), missing)) << m.message();
}

TEST(Pgm, WriteToMissingDirectoryFailsNamingFile) {
    const std::string path = temp_path("no_dir") + "/x.pgm";
    const Image img(2, 2, 9);
    auto r = write_pgm(path, img.view());
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), path)) << r.message();
    EXPECT_FALSE(write_pgm(temp_path("empty_img.pgm"), ImageView{}).ok());
}

// ---------------------------------------------------------------- Y4M

TEST(Y4mHeader, ParsesTokensInAnyOrderAndIgnoresUnknown) {
    auto h = parse_y4m_header("YUV4MPEG2 Cmono XYSCSS=420JPEG F30000:1001 H480 Ip A1:1 W640 Zfoo", "h.y4m");
    ASSERT_TRUE(h.ok()) << h.message();
    EXPECT_EQ(h->width, 640);
    EXPECT_EQ(h->height, 480);
    EXPECT_EQ(h->fps_num, 30000);
    EXPECT_EQ(h->fps_den, 1001);
    EXPECT_EQ(h->colorspace, "mono");
    EXPECT_EQ(h->chroma_bytes, 0u);
}

TEST(Y4mHeader, ChromaSizesPerColourSpace) {
    struct Case {
        const char* c;
        std::size_t chroma;
    };
    // 5×3: odd sizes round the subsampled planes up.
    const Case cases[] = {{"mono", 0}, {"420jpeg", 2 * 3 * 2}, {"420paldv", 12},  {"420mpeg2", 12},
                          {"420", 12}, {"422", 2 * 3 * 3},     {"444", 2 * 5 * 3}};
    for (const auto& c : cases) {
        auto h = parse_y4m_header(std::string("YUV4MPEG2 W5 H3 F25:1 C") + c.c, "c.y4m");
        ASSERT_TRUE(h.ok()) << c.c << ": " << h.message();
        EXPECT_EQ(h->chroma_bytes, c.chroma) << c.c;
        EXPECT_EQ(h->colorspace, c.c);
    }
    auto dflt = parse_y4m_header("YUV4MPEG2 W5 H3", "d.y4m");
    ASSERT_TRUE(dflt.ok()) << dflt.message();
    EXPECT_EQ(dflt->colorspace, "420jpeg");
    EXPECT_EQ(dflt->chroma_bytes, 12u);
    EXPECT_EQ(dflt->fps_num, 0);
}

TEST(Y4mHeader, RefusesHighBitDepthAndUnknownColourSpaces) {
    for (const char* c : {"420p10", "422p12", "444p16", "mono16"}) {
        auto h = parse_y4m_header(std::string("YUV4MPEG2 W4 H4 C") + c, "deep.y4m");
        ASSERT_FALSE(h.ok()) << c;
        EXPECT_TRUE(contains(h.message(), "deep.y4m")) << h.message();
        EXPECT_TRUE(contains(h.message(), "8-bit")) << h.message();
    }
    auto odd = parse_y4m_header("YUV4MPEG2 W4 H4 Cweird", "odd.y4m");
    ASSERT_FALSE(odd.ok());
    EXPECT_TRUE(contains(odd.message(), "weird")) << odd.message();
}

TEST(Y4mHeader, RefusesBadOrAbsurdHeaders) {
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG W4 H4", "a").ok());
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2X W4 H4", "a").ok());
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2 H4", "a").ok());
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2 W0 H4", "a").ok());
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2 W-4 H4", "a").ok());
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2 W4x H4", "a").ok());
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2 W4 H4 F30", "a").ok());
    auto huge = parse_y4m_header("YUV4MPEG2 W100000 H100000", "huge.y4m");
    ASSERT_FALSE(huge.ok());
    EXPECT_TRUE(contains(huge.message(), "too large")) << huge.message();
    EXPECT_FALSE(parse_y4m_header("YUV4MPEG2 W99999999999999999999 H4", "a").ok());
    // Two 12-digit sides: their product overflows 64 bits (found by fuzz_y4m; UBSan aborts on it).
    auto overflow = parse_y4m_header("YUV4MPEG2 W846444414040 H464464444444", "wide.y4m");
    ASSERT_FALSE(overflow.ok());
    EXPECT_TRUE(contains(overflow.message(), "too large")) << overflow.message();
}

// A stream of `frames` frames of w×h; frame i's luma is pattern_image(w, h, i) and its
// chroma bytes are 0xEE, so a reader that misplaces chroma reads wrong luma next frame.
std::string y4m_stream(const std::string& header, int w, int h, std::size_t chroma, int frames) {
    std::string s = header + "\n";
    for (int i = 0; i < frames; ++i) {
        s += (i % 2) ? "FRAME Ixyz\n" : "FRAME\n";
        const Image img = pattern_image(w, h, i);
        s.append(reinterpret_cast<const char*>(img.data()), static_cast<std::size_t>(w * h));
        s.append(chroma, '\xEE');
    }
    return s;
}

void expect_luma(const Image& got, int seed) {
    const Image want = pattern_image(got.width(), got.height(), seed);
    for (int y = 0; y < got.height(); ++y)
        for (int x = 0; x < got.width(); ++x)
            ASSERT_EQ(got.at(x, y), want.at(x, y)) << "frame seed " << seed << " at " << x << "," << y;
}

class Y4mColourSpaces : public ::testing::TestWithParam<std::pair<const char*, std::size_t>> {};

TEST_P(Y4mColourSpaces, ReadsLumaOfEveryFrameThenCleanEofThenRewinds) {
    const auto [cs, chroma] = GetParam();
    const int w = 5, h = 3;
    const std::string path = temp_path(std::string("cs_") + cs + ".y4m");
    write_file(path, y4m_stream(std::string("YUV4MPEG2 W5 H3 F25:1 Ip A1:1 C") + cs, w, h, chroma, 3));
    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    Y4mReader& r = *reader.value();
    EXPECT_EQ(r.header().chroma_bytes, chroma);
    Image luma(w, h);
    for (int i = 0; i < 3; ++i) {
        auto got = r.read_frame(luma.mutable_view());
        ASSERT_TRUE(got.ok()) << got.message();
        ASSERT_TRUE(got.value()) << "frame " << i;
        expect_luma(luma, i);
    }
    EXPECT_EQ(r.frames_read(), 3);
    auto end = r.read_frame(luma.mutable_view());
    ASSERT_TRUE(end.ok()) << end.message();
    EXPECT_FALSE(end.value());

    ASSERT_TRUE(r.rewind().ok());
    EXPECT_EQ(r.frames_read(), 0);
    auto again = r.read_frame(luma.mutable_view());
    ASSERT_TRUE(again.ok() && again.value());
    expect_luma(luma, 0);
    std::remove(path.c_str());
}

INSTANTIATE_TEST_SUITE_P(All, Y4mColourSpaces,
                         ::testing::Values(std::make_pair("mono", std::size_t{0}),
                                           std::make_pair("420jpeg", std::size_t{12}),
                                           std::make_pair("420mpeg2", std::size_t{12}),
                                           std::make_pair("422", std::size_t{18}),
                                           std::make_pair("444", std::size_t{30})));

TEST(Y4mReader, ReadsIntoStridedView) {
    const std::string path = temp_path("strided.y4m");
    write_file(path, y4m_stream("YUV4MPEG2 W4 H2 Cmono", 4, 2, 0, 1));
    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    std::vector<std::uint8_t> buf(2 * 9, 0x55);
    auto got = reader.value()->read_frame(MutableImageView{buf.data(), 4, 2, 9});
    ASSERT_TRUE(got.ok() && got.value());
    const Image want = pattern_image(4, 2, 0);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x) EXPECT_EQ(buf[static_cast<std::size_t>(y * 9 + x)], want.at(x, y));
    EXPECT_EQ(buf[4], 0x55) << "padding written";
    std::remove(path.c_str());
}

TEST(Y4mReader, HeaderOnlyIsCleanEof) {
    const std::string path = temp_path("noframes.y4m");
    write_file(path, "YUV4MPEG2 W4 H4 Cmono\n");
    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    Image luma(4, 4);
    auto got = reader.value()->read_frame(luma.mutable_view());
    ASSERT_TRUE(got.ok()) << got.message();
    EXPECT_FALSE(got.value());
    std::remove(path.c_str());
}

TEST(Y4mReader, TruncatedFrameNamesFileAndFrame) {
    const std::string path = temp_path("trunc.y4m");
    std::string s = y4m_stream("YUV4MPEG2 W4 H4 C420jpeg", 4, 4, 8, 2);
    s.resize(s.size() - 3);  // inside the second frame's chroma
    write_file(path, s);
    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    Image luma(4, 4);
    auto first = reader.value()->read_frame(luma.mutable_view());
    ASSERT_TRUE(first.ok() && first.value());
    auto second = reader.value()->read_frame(luma.mutable_view());
    ASSERT_FALSE(second.ok());
    EXPECT_TRUE(contains(second.message(), path)) << second.message();
    EXPECT_TRUE(contains(second.message(), "frame 1")) << second.message();
    EXPECT_TRUE(contains(second.message(), "truncated")) << second.message();
    std::remove(path.c_str());

    // Cut inside the luma, and inside the FRAME line.
    write_file(path, "YUV4MPEG2 W4 H4 Cmono\nFRAME\nabc");
    auto r2 = Y4mReader::open(path);
    ASSERT_TRUE(r2.ok());
    auto f2 = r2.value()->read_frame(luma.mutable_view());
    ASSERT_FALSE(f2.ok());
    EXPECT_TRUE(contains(f2.message(), "expected 16 bytes, got 3")) << f2.message();
    write_file(path, "YUV4MPEG2 W4 H4 Cmono\nFRA");
    auto r3 = Y4mReader::open(path);
    ASSERT_TRUE(r3.ok());
    auto f3 = r3.value()->read_frame(luma.mutable_view());
    ASSERT_FALSE(f3.ok());
    EXPECT_TRUE(contains(f3.message(), "frame 0")) << f3.message();
    std::remove(path.c_str());
}

TEST(Y4mReader, BadFrameMarkerNamesFileAndFrame) {
    const std::string path = temp_path("badmarker.y4m");
    std::string s = y4m_stream("YUV4MPEG2 W2 H2 Cmono", 2, 2, 0, 1);
    s += "FRAMX\nabcd";
    write_file(path, s);
    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    Image luma(2, 2);
    ASSERT_TRUE(reader.value()->read_frame(luma.mutable_view()).value());
    auto bad = reader.value()->read_frame(luma.mutable_view());
    ASSERT_FALSE(bad.ok());
    EXPECT_TRUE(contains(bad.message(), path)) << bad.message();
    EXPECT_TRUE(contains(bad.message(), "frame 1")) << bad.message();
    EXPECT_TRUE(contains(bad.message(), "bad FRAME marker")) << bad.message();
    std::remove(path.c_str());
}

TEST(Y4mReader, WrongBufferSizeRefused) {
    const std::string path = temp_path("size.y4m");
    write_file(path, y4m_stream("YUV4MPEG2 W4 H4 Cmono", 4, 4, 0, 1));
    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok());
    Image small(3, 4);
    EXPECT_FALSE(reader.value()->read_frame(small.mutable_view()).ok());
    std::remove(path.c_str());
}

TEST(Y4mReader, OpenRefusesNonY4mAndOverlongHeader) {
    const std::string path = temp_path("bad.y4m");
    write_file(path, "P5 2 2 255\nabcd");
    auto a = Y4mReader::open(path);
    ASSERT_FALSE(a.ok());
    EXPECT_TRUE(contains(a.message(), path)) << a.message();
    write_file(path, "YUV4MPEG2 W2 H2 X" + std::string(5000, 'y') + "\n");
    auto b = Y4mReader::open(path);
    ASSERT_FALSE(b.ok());
    EXPECT_TRUE(contains(b.message(), "too long")) << b.message();
    write_file(path, "");
    EXPECT_FALSE(Y4mReader::open(path).ok());
    std::remove(path.c_str());
    EXPECT_FALSE(Y4mReader::open(temp_path("missing.y4m")).ok());
}

TEST(Y4mWriter, WritesMonoThatReaderReadsBack) {
    const std::string path = temp_path("written.y4m");
    {
        auto writer = Y4mWriter::create(path, 6, 4, 30000, 1001);
        ASSERT_TRUE(writer.ok()) << writer.message();
        for (int i = 0; i < 3; ++i) ASSERT_TRUE(writer.value()->write_frame(pattern_image(6, 4, i).view()).ok());
        const Image wrong(5, 4);
        EXPECT_FALSE(writer.value()->write_frame(wrong.view()).ok());
        ASSERT_TRUE(writer.value()->close().ok());
    }
    const std::string bytes = read_file(path);
    EXPECT_EQ(bytes.substr(0, 48), "YUV4MPEG2 W6 H4 F30000:1001 Ip A1:1 Cmono\nFRAME\n");
    EXPECT_EQ(bytes.size(), 42u + 3u * (6u + 24u));

    auto reader = Y4mReader::open(path);
    ASSERT_TRUE(reader.ok()) << reader.message();
    EXPECT_EQ(reader.value()->header().colorspace, "mono");
    EXPECT_EQ(reader.value()->header().fps_num, 30000);
    Image luma(6, 4);
    for (int i = 0; i < 3; ++i) {
        auto got = reader.value()->read_frame(luma.mutable_view());
        ASSERT_TRUE(got.ok() && got.value()) << i;
        expect_luma(luma, i);
    }
    EXPECT_FALSE(reader.value()->read_frame(luma.mutable_view()).value());
    std::remove(path.c_str());
}

TEST(Y4mWriter, RefusesBadSizeAndMissingDirectory) {
    EXPECT_FALSE(Y4mWriter::create(temp_path("z.y4m"), 0, 4, 30, 1).ok());
    auto r = Y4mWriter::create(temp_path("nodir") + "/a.y4m", 4, 4, 30, 1);
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), "a.y4m")) << r.message();
}

// ---------------------------------------------------------------- PNG

// Reads a PNG back with libpng's simplified API in the requested format.
bool read_png(const std::string& path, png_uint_32 format, int& w, int& h, std::vector<std::uint8_t>& pixels) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&image, path.c_str())) return false;
    image.format = format;
    pixels.assign(PNG_IMAGE_SIZE(image), 0);
    if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) {
        png_image_free(&image);
        return false;
    }
    w = static_cast<int>(image.width);
    h = static_cast<int>(image.height);
    return true;
}

TEST(Png, RgbRoundTripsThroughLibpng) {
    const std::string path = temp_path("rgb.png");
    RgbImage img(5, 3);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 5; ++x) {
            img.at(x, y)[0] = static_cast<std::uint8_t>(x * 50);
            img.at(x, y)[1] = static_cast<std::uint8_t>(y * 100);
            img.at(x, y)[2] = static_cast<std::uint8_t>(255 - x - y);
        }
    ASSERT_TRUE(write_png(path, img).ok());
    EXPECT_FALSE(file_exists(path + ".tmp." + std::to_string(::getpid())));
    const std::string bytes = read_file(path);
    ASSERT_GE(bytes.size(), 8u);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    int w = 0, h = 0;
    std::vector<std::uint8_t> px;
    ASSERT_TRUE(read_png(path, PNG_FORMAT_RGB, w, h, px));
    EXPECT_EQ(w, 5);
    EXPECT_EQ(h, 3);
    EXPECT_EQ(px, img.rgb);
    std::remove(path.c_str());
}

TEST(Png, GrayHonoursStride) {
    const std::string path = temp_path("gray.png");
    const Image big = pattern_image(9, 6, 3);
    const ImageView window = big.view().crop(2, 1, 5, 4);
    ASSERT_TRUE(write_png_gray(path, window).ok());
    int w = 0, h = 0;
    std::vector<std::uint8_t> px;
    ASSERT_TRUE(read_png(path, PNG_FORMAT_GRAY, w, h, px));
    ASSERT_EQ(w, 5);
    ASSERT_EQ(h, 4);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 5; ++x) EXPECT_EQ(px[static_cast<std::size_t>(y * 5 + x)], big.at(x + 2, y + 1));
    std::remove(path.c_str());
}

TEST(Png, FromGrayCopiesIntoAllChannels) {
    const Image g = pattern_image(4, 3, 5);
    const RgbImage rgb = RgbImage::from_gray(g.view());
    ASSERT_EQ(rgb.width, 4);
    ASSERT_EQ(rgb.height, 3);
    ASSERT_EQ(rgb.rgb.size(), 36u);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x)
            for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb.at(x, y)[c], g.at(x, y));
    EXPECT_TRUE(RgbImage::from_gray(ImageView{}).empty());
}

TEST(Png, ErrorsNameTheFile) {
    const std::string path = temp_path("nodir") + "/p.png";
    auto r = write_png(path, RgbImage(2, 2));
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.message(), path)) << r.message();
    EXPECT_FALSE(write_png(temp_path("e.png"), RgbImage()).ok());
    EXPECT_FALSE(write_png_gray(temp_path("e.png"), ImageView{}).ok());
    EXPECT_FALSE(file_exists(temp_path("e.png")));
}

// ---------------------------------------------------------------- drawing

constexpr Rgb kRed{255, 0, 0};

bool is_set(const RgbImage& img, int x, int y) {
    const std::uint8_t* p = img.at(x, y);
    return p[0] == 255 && p[1] == 0 && p[2] == 0;
}

int count_set(const RgbImage& img) {
    int n = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) n += is_set(img, x, y);
    return n;
}

TEST(Draw, HorizontalLineCoversExactlyItsPixels) {
    RgbImage img(10, 5);
    draw_line(img, 1.0, 2.0, 6.0, 2.0, kRed);
    EXPECT_EQ(count_set(img), 6);
    for (int x = 1; x <= 6; ++x) EXPECT_TRUE(is_set(img, x, 2)) << x;
    EXPECT_FALSE(is_set(img, 0, 2));
    EXPECT_FALSE(is_set(img, 7, 2));
}

TEST(Draw, SubPixelEndpointsRound) {
    RgbImage img(10, 10);
    draw_line(img, 1.4, 1.6, 1.4, 4.4, kRed);  // x rounds to 1, y runs 2..4
    EXPECT_TRUE(is_set(img, 1, 2));
    EXPECT_TRUE(is_set(img, 1, 4));
    EXPECT_FALSE(is_set(img, 1, 1));
    EXPECT_FALSE(is_set(img, 1, 5));
    EXPECT_FALSE(is_set(img, 2, 3));
}

TEST(Draw, DiagonalAndThickLines) {
    RgbImage img(8, 8);
    draw_line(img, 0, 0, 7, 7, kRed);
    for (int i = 0; i < 8; ++i) EXPECT_TRUE(is_set(img, i, i)) << i;
    EXPECT_EQ(count_set(img), 8);

    RgbImage thick(12, 12);
    draw_line(thick, 2, 5, 9, 5, kRed, 3);
    for (int x = 2; x <= 9; ++x)
        for (int y = 4; y <= 6; ++y) EXPECT_TRUE(is_set(thick, x, y)) << x << "," << y;
    EXPECT_EQ(count_set(thick), 8 * 3 + 2 * 3);  // the square pen overhangs each end by 1
}

TEST(Draw, LinesFarOutsideAreClippedNotCrashing) {
    RgbImage img(16, 16);
    draw_line(img, -1e9, -1e9, 1e9, 1e9, kRed, 5);
    for (int i = 0; i < 16; ++i) EXPECT_TRUE(is_set(img, i, i)) << i;
    RgbImage outside(16, 16);
    draw_line(outside, -100, -5, 500, -5, kRed);
    draw_line(outside, 1e300, 3, -1e300, 3e300, kRed, 1000000);
    draw_line(outside, std::nan(""), 0, 5, 5, kRed);
    draw_line(outside, 0, 0, INFINITY, 5, kRed);
    draw_cross(outside, -1000, 8, 10, kRed);
    draw_circle(outside, 1e12, 1e12, 5, kRed);
    draw_circle(outside, 8, 8, std::nan(""), kRed);
    draw_circle(outside, 8, 8, -3, kRed);
    draw_text(outside, 2000000000, 2000000000, "far away", kRed, 64);
    draw_text(outside, -2000000000, 5, "left of it", kRed, 64);
    put_pixel(outside, -1, 3, kRed);
    put_pixel(outside, 16, 3, kRed);
    EXPECT_EQ(count_set(outside), 0);
    RgbImage empty;
    draw_line(empty, 0, 0, 5, 5, kRed);
    draw_circle(empty, 0, 0, 5, kRed);
    draw_text(empty, 0, 0, "x", kRed);
    EXPECT_TRUE(empty.rgb.empty());
}

TEST(Draw, CrossArms) {
    RgbImage img(11, 11);
    draw_cross(img, 5, 5, 2, kRed);
    EXPECT_EQ(count_set(img), 9);
    EXPECT_TRUE(is_set(img, 3, 5));
    EXPECT_TRUE(is_set(img, 7, 5));
    EXPECT_TRUE(is_set(img, 5, 3));
    EXPECT_TRUE(is_set(img, 5, 7));
    EXPECT_FALSE(is_set(img, 6, 6));
    RgbImage corner(5, 5);
    draw_cross(corner, 0, 0, 3, kRed);  // clipped at the corner
    EXPECT_EQ(count_set(corner), 7);
}

TEST(Draw, CircleIsExactlyTheHalfPixelAnnulus) {
    const double cx = 10.3, cy = 9.8, r = 6.0;
    RgbImage img(24, 20);
    draw_circle(img, cx, cy, r, kRed);
    int on = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const double d = std::hypot(x - cx, y - cy);
            const bool want = std::abs(d - r) <= 0.5 - 1e-9;
            if (std::abs(std::abs(d - r) - 0.5) < 1e-6) continue;  // on the boundary: either is fine
            EXPECT_EQ(is_set(img, x, y), want) << x << "," << y << " d=" << d;
            on += want;
        }
    EXPECT_GT(on, 30);
    EXPECT_FALSE(is_set(img, 10, 10));  // centre
    // Clipped: a circle crossing the border draws the inside part only.
    RgbImage clip(10, 10);
    draw_circle(clip, 0, 0, 5, kRed);
    EXPECT_TRUE(is_set(clip, 5, 0));
    EXPECT_TRUE(is_set(clip, 0, 5));
    EXPECT_FALSE(is_set(clip, 0, 0));
}

TEST(Draw, TextUsesTheGlyphBitmap) {
    RgbImage img(20, 10);
    draw_text(img, 1, 1, "1", kRed);
    // '1': rows 00100, 01100, 00100 ×4, 01110.
    EXPECT_TRUE(is_set(img, 1 + 2, 1 + 0));
    EXPECT_FALSE(is_set(img, 1 + 1, 1 + 0));
    EXPECT_TRUE(is_set(img, 1 + 1, 1 + 1));
    EXPECT_TRUE(is_set(img, 1 + 3, 1 + 6));
    EXPECT_FALSE(is_set(img, 1 + 4, 1 + 5));
    EXPECT_EQ(count_set(img), 1 + 2 + 4 + 3);

    RgbImage big(20, 20);
    draw_text(big, 0, 0, "1", kRed, 2);
    EXPECT_EQ(count_set(big), 4 * 10);
    EXPECT_TRUE(is_set(big, 4, 0));
    EXPECT_TRUE(is_set(big, 5, 1));
}

TEST(Draw, TextNewlineAndUnprintable) {
    RgbImage a(30, 20), b(30, 20);
    draw_text(a, 0, 0, "A\nB", kRed);
    draw_text(b, 0, 0, "A", kRed);
    draw_text(b, 0, kFontLineHeight, "B", kRed);
    EXPECT_EQ(a.rgb, b.rgb);
    RgbImage c(10, 10), d(10, 10);
    draw_text(c, 0, 0, "\x01", kRed);
    draw_text(d, 0, 0, "?", kRed);
    EXPECT_EQ(c.rgb, d.rgb);
    EXPECT_GT(count_set(c), 0);
    EXPECT_EQ(text_width("ab\nabcd"), 4 * kFontAdvance - 1);
    EXPECT_EQ(text_width("", 3), 0);
}

TEST(Draw, TextClippedAtEdges) {
    RgbImage img(8, 8);
    draw_text(img, -3, -3, "8", kRed, 1);
    // '8' row 3 (y = 0 here) is 01110: columns 1..3 → x = -2..0, so only (0, 0) of that row.
    EXPECT_TRUE(is_set(img, 0, 0));
    EXPECT_FALSE(is_set(img, 1, 0));
    RgbImage right(8, 8);
    draw_text(right, 6, 6, "WWW", kRed, 3);
    EXPECT_TRUE(is_set(right, 7, 7));
}

TEST(Draw, EveryPrintableGlyphIsDistinctAndNonEmpty) {
    std::set<std::vector<std::uint8_t>> seen;
    for (int c = 33; c <= 126; ++c) {
        RgbImage img(6, 8);
        const char ch = static_cast<char>(c);
        draw_text(img, 0, 0, std::string_view(&ch, 1), kRed);
        EXPECT_GT(count_set(img), 0) << "glyph '" << ch << "' is empty";
        EXPECT_TRUE(seen.insert(img.rgb).second) << "glyph '" << ch << "' duplicates another";
        // Glyphs stay inside their 5×7 cell.
        for (int y = 0; y < 8; ++y) EXPECT_FALSE(is_set(img, 5, y)) << ch;
        for (int x = 0; x < 6; ++x) EXPECT_FALSE(is_set(img, x, 7)) << ch;
    }
    RgbImage space(6, 8);
    draw_text(space, 0, 0, " ", kRed);
    EXPECT_EQ(count_set(space), 0);
}

}  // namespace
}  // namespace teleaid
