#include "image.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <system_error>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>
#include <stb/stb_easy_font.h>

#include <simffd/error.hpp>

namespace simffd::app {

void write_file_atomic(const std::string& path, std::span<const std::uint8_t> bytes) {
    namespace fs = std::filesystem;
    std::random_device rd;
    const std::string tmp = path + ".tmp" + std::to_string(rd() & 0xffffff);
    errno = 0;
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f)
        throw Error("cannot write '" + path + "': cannot create a temporary file: " + std::strerror(errno));
    bool ok = bytes.empty() || std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    ok = std::fflush(f) == 0 && ok;
    int err = errno;
    ok = std::fclose(f) == 0 && ok;
    if (!err) err = errno;
    std::error_code ec;
    if (ok) fs::rename(tmp, path, ec);
    if (!ok || ec) {
        std::error_code ignored;
        fs::remove(tmp, ignored);
        throw Error("cannot write '" + path + "'" +
                    (ok ? ": rename failed: " + ec.message()
                        : std::string(": write failed: ") + std::strerror(err ? err : EIO)));
    }
}

void write_file_atomic(const std::string& path, const std::string& text) {
    write_file_atomic(path, std::span<const std::uint8_t>(
                                reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

std::vector<std::uint8_t> encode_png(const Image& image) {
    // stb_image_write sizes its filter buffers with int arithmetic ((4·w + 1)·h bytes and
    // more): refuse well before that overflows rather than write a corrupt file.
    if (image.width <= 0 || image.height <= 0 ||
        (4 * std::uint64_t(image.width) + 1) * std::uint64_t(image.height) > kMaxPngBytes)
        throw Error("PNG of " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                    " pixels is beyond the " + std::to_string(kMaxPngBytes >> 20) + " MiB the encoder handles");
    std::vector<std::uint8_t> out;
    auto sink = [](void* context, void* data, int size) {
        auto* v = static_cast<std::vector<std::uint8_t>*>(context);
        auto* p = static_cast<std::uint8_t*>(data);
        v->insert(v->end(), p, p + size);
    };
    if (!stbi_write_png_to_func(sink, &out, image.width, image.height, 4, image.rgba.data(),
                                image.width * 4))
        throw Error("PNG encoding failed");
    return out;
}

void write_png(const std::string& path, const Image& image) {
    write_file_atomic(path, encode_png(image));
}

Image downsample2(const Image& in) {
    Image out;
    out.width = in.width / 2;
    out.height = in.height / 2;
    out.rgba.resize(std::size_t(out.width) * out.height * 4);
    for (int y = 0; y < out.height; ++y)
        for (int x = 0; x < out.width; ++x)
            for (int c = 0; c < 4; ++c) {
                auto at = [&](int xx, int yy) {
                    return int(in.rgba[(std::size_t(yy) * in.width + xx) * 4 + c]);
                };
                int s = at(2 * x, 2 * y) + at(2 * x + 1, 2 * y) + at(2 * x, 2 * y + 1) +
                        at(2 * x + 1, 2 * y + 1);
                out.rgba[(std::size_t(y) * out.width + x) * 4 + c] = std::uint8_t((s + 2) / 4);
            }
    return out;
}

void draw_text(Image& image, int x, int y, const std::string& text, std::uint32_t rgba, int scale) {
    // stb_easy_font emits axis-aligned quads (4 vertices of 16 bytes: x, y, z, colour).
    static thread_local std::vector<char> buffer(64 * 1024);
    std::string copy = text;
    const int quads = stb_easy_font_print(0, 0, copy.data(), nullptr, buffer.data(), int(buffer.size()));
    for (int q = 0; q < quads; ++q) {
        const float* v = reinterpret_cast<const float*>(buffer.data() + q * 64);
        const int x0 = x + int(v[0] * scale), y0 = y + int(v[1] * scale);
        const int x1 = x + int(v[8] * scale), y1 = y + int(v[9] * scale);
        for (int py = std::max(y0, 0); py < std::min(y1, image.height); ++py)
            for (int px = std::max(x0, 0); px < std::min(x1, image.width); ++px)
                for (int c = 0; c < 4; ++c)
                    image.rgba[(std::size_t(py) * image.width + px) * 4 + c] = std::uint8_t(rgba >> (8 * c));
    }
}

int text_width(const std::string& text) {
    std::string copy = text;
    return stb_easy_font_width(copy.data());
}

void label(Image& image, const std::string& text, int scale) {
    std::string copy = text;
    const int w1 = stb_easy_font_width(copy.data());
    while (scale > 1 && (w1 + 3) * scale > image.width) --scale;  // fit the width if it can
    const int w = w1 * scale, h = stb_easy_font_height(copy.data()) * scale;
    // A dark box behind the text, top left.
    for (int py = 0; py < std::min(h + 3 * scale, image.height); ++py)
        for (int px = 0; px < std::min(w + 3 * scale, image.width); ++px)
            for (int c = 0; c < 3; ++c) {
                auto& b = image.rgba[(std::size_t(py) * image.width + px) * 4 + c];
                b = std::uint8_t(b / 4);
            }
    draw_text(image, 2 * scale, 2 * scale, text, 0xffe8e8e8u, scale);
}

Image contact_sheet(std::span<const Image> tiles, int columns, int gap, std::uint32_t bg) {
    Image out;
    if (tiles.empty()) return out;
    const int tw = tiles[0].width, th = tiles[0].height;
    const int n = int(tiles.size());
    const int cols = std::min(columns, n), rows = (n + cols - 1) / cols;
    out.width = cols * tw + (cols + 1) * gap;
    out.height = rows * th + (rows + 1) * gap;
    out.rgba.resize(std::size_t(out.width) * out.height * 4);
    for (std::size_t i = 0; i < out.rgba.size(); i += 4)
        for (int c = 0; c < 4; ++c) out.rgba[i + c] = std::uint8_t(bg >> (8 * c));
    for (int t = 0; t < n; ++t) {
        if (tiles[t].width != tw || tiles[t].height != th)
            throw Error("contact sheet: tiles differ in size");
        const int ox = gap + (t % cols) * (tw + gap), oy = gap + (t / cols) * (th + gap);
        for (int y = 0; y < th; ++y)
            std::copy_n(&tiles[t].rgba[std::size_t(y) * tw * 4], std::size_t(tw) * 4,
                        &out.rgba[(std::size_t(oy + y) * out.width + ox) * 4]);
    }
    return out;
}

}  // namespace simffd::app
