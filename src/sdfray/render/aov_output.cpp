#include "sdfray/render/aov_output.hpp"

#include <fmt/format.h>
#include <tinyexr.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstring>
#include <numeric>

#include "sdfray/io/font.hpp"

namespace sdfray {

const uint8_t kReasonColors[3][3] = {{51, 204, 51}, {38, 64, 153}, {230, 25, 25}};

namespace {

struct Rgb {
  uint8_t c[3];
};

uint8_t to8(float v) { return static_cast<uint8_t>(std::clamp(v, 0.f, 1.f) * 255.f + 0.5f); }
Rgb rgb(float r, float g, float b) { return {{to8(r), to8(g), to8(b)}}; }

// The heat map of the steps picture: black, violet, red, orange, pale yellow.
Rgb heat(float t) {
  static const float stops[5][3] = {{0, 0, 0}, {0.30f, 0.05f, 0.50f}, {0.85f, 0.15f, 0.20f}, {1, 0.60f, 0}, {1, 1, 0.80f}};
  t = std::clamp(t, 0.f, 1.f) * 4.f;
  int i = std::min(static_cast<int>(t), 3);
  float a = t - i;
  return rgb(stops[i][0] + (stops[i + 1][0] - stops[i][0]) * a, stops[i][1] + (stops[i + 1][1] - stops[i][1]) * a,
             stops[i][2] + (stops[i + 1][2] - stops[i][2]) * a);
}

// A colour per material id: evenly spread hues (golden-angle steps), fixed saturation.
Rgb material_color(int id) {
  if (id <= 1) return rgb(0.55f, 0.55f, 0.55f);
  float h = std::fmod(static_cast<float>(id) * 0.618034f, 1.f) * 6.f;
  float x = 1.f - std::fabs(std::fmod(h, 2.f) - 1.f);
  float r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0: r = 1, g = x; break;
    case 1: r = x, g = 1; break;
    case 2: g = 1, b = x; break;
    case 3: g = x, b = 1; break;
    case 4: r = x, b = 1; break;
    default: r = 1, b = x; break;
  }
  return rgb(0.2f + 0.7f * r, 0.2f + 0.7f * g, 0.2f + 0.7f * b);
}

// Brightness for |f| / epsilon on a log scale: 1 at epsilon (or below), rising to 1e4 epsilon.
float f_brightness(float ratio) {
  if (!(ratio > 1.f)) return 0.35f;
  return 0.35f + 0.65f * std::clamp(std::log10(ratio) / 4.f, 0.f, 1.f);
}

Rgb f_color(float f, float eps) {
  if (f != f) return rgb(1, 0, 1);
  float b = f_brightness(std::fabs(f) / eps);
  if (std::fabs(f) < eps) return rgb(0.15f, 0.8f, 0.15f);
  if (f < 0.f) return rgb(b + 0.1f, 0.1f, 0.1f);
  return rgb(0.1f, 0.2f, b + 0.1f);
}

struct Band {
  Image8* img;
  int y0, scale, x;
  const uint8_t text[3] = {230, 230, 230};
  void swatch(Rgb c, const std::string& label) {
    const int s = kGlyphHeight * scale;
    fill(x, y0, s, s, c);
    x += s + 2 * scale;
    x = draw_text(*img, x, y0, label, text, scale) + 3 * kGlyphAdvance * scale / 2;
  }
  void label(const std::string& t) { x = draw_text(*img, x, y0, t, text, scale) + kGlyphAdvance * scale; }
  void ramp(int width, Rgb (*fn)(float)) {
    const int s = kGlyphHeight * scale;
    for (int i = 0; i < width; ++i) fill(x + i, y0, 1, s, fn(static_cast<float>(i) / std::max(width - 1, 1)));
    x += width + kGlyphAdvance * scale;
  }
  void fill(int x0, int y, int w, int h, Rgb c) {
    for (int yy = y; yy < std::min(y + h, img->height); ++yy)
      for (int xx = std::max(x0, 0); xx < std::min(x0 + w, img->width); ++xx)
        std::memcpy(&img->rgb[(static_cast<size_t>(yy) * img->width + xx) * 3], c.c, 3);
  }
};

Rgb grey_ramp(float t) { return rgb(1.f - 0.8f * t, 1.f - 0.8f * t, 1.f - 0.8f * t); }
Rgb heat_ramp(float t) { return heat(t); }

std::string short_number(float v) { return fmt::format("{:.3g}", v); }

}  // namespace

std::string aov_picture_path(const std::string& base, Aov layer) {
  std::string stem = base;
  for (const char* ext : {".png", ".ppm", ".exr"}) {
    size_t n = std::strlen(ext);
    bool match = stem.size() >= n;
    for (size_t i = 0; match && i < n; ++i)
      match = std::tolower(static_cast<unsigned char>(stem[stem.size() - n + i])) == ext[i];
    if (match) {
      stem.resize(stem.size() - n);
      break;
    }
  }
  return stem + "-" + aov_name(layer) + ".png";
}

Image8 aov_picture(const AovImages& aov, Aov layer, const AovLegend& legend) {
  const int w = aov.width, h = aov.height;
  const int scale = std::clamp(w / 400, 1, 3);
  const int band = (kGlyphHeight + 6) * scale;
  Image8 img;
  img.width = w;
  img.height = h + band;
  img.rgb.assign(static_cast<size_t>(img.width) * img.height * 3, 24);
  const size_t n = static_cast<size_t>(w) * h;
  auto put = [&](size_t i, Rgb c) { std::memcpy(&img.rgb[i * 3], c.c, 3); };
  const bool has_reason = !aov.reason.empty();
  auto is_hit = [&](size_t i) { return has_reason ? aov.reason[i] == 0.f : true; };
  Band b{&img, h + 3 * scale, scale, 2 * scale};
  switch (layer) {
    case Aov::Depth: {
      float lo = INFINITY, hi = -INFINITY;
      for (size_t i = 0; i < n; ++i)
        if (is_hit(i)) lo = std::min(lo, aov.depth[i]), hi = std::max(hi, aov.depth[i]);
      if (!(lo <= hi)) lo = 0, hi = 1;
      // Log scale between the nearest and farthest hit: equal ratios of distance, equal steps.
      lo = std::max(lo, 1e-6f);
      hi = std::max(hi, lo);
      const float span = hi > lo ? std::log(hi / lo) : 1.f;
      for (size_t i = 0; i < n; ++i)
        put(i, is_hit(i) ? grey_ramp(std::log(std::max(aov.depth[i], lo) / lo) / span) : rgb(0.05f, 0.08f, 0.25f));
      b.label("depth (log)");
      b.label(short_number(lo));
      b.ramp(std::max(w / 5, 8), grey_ramp);
      b.label(short_number(hi));
      if (has_reason) b.swatch(rgb(0.05f, 0.08f, 0.25f), "no hit");
      break;
    }
    case Aov::Normal:
      for (size_t i = 0; i < n; ++i) {
        const float* v = &aov.normal[3 * i];
        bool none = v[0] == 0.f && v[1] == 0.f && v[2] == 0.f;
        put(i, none ? rgb(0, 0, 0) : rgb(v[0] * 0.5f + 0.5f, v[1] * 0.5f + 0.5f, v[2] * 0.5f + 0.5f));
      }
      b.label("normal: rgb = n/2 + 1/2");
      b.swatch(rgb(1, 0.5f, 0.5f), "+x");
      b.swatch(rgb(0.5f, 1, 0.5f), "+y");
      b.swatch(rgb(0.5f, 0.5f, 1), "+z");
      break;
    case Aov::Steps: {
      const float top = static_cast<float>(std::max(legend.max_steps, 1));
      for (size_t i = 0; i < n; ++i) put(i, heat(aov.steps[i] / top));
      b.label("steps 0");
      b.ramp(std::max(w / 4, 8), heat_ramp);
      b.label(std::to_string(legend.max_steps));
      break;
    }
    case Aov::Reason: {
      uint64_t count[3] = {0, 0, 0};
      for (size_t i = 0; i < n; ++i) {
        int r = std::clamp(static_cast<int>(aov.reason[i]), 0, 2);
        count[r]++;
        put(i, Rgb{{kReasonColors[r][0], kReasonColors[r][1], kReasonColors[r][2]}});
      }
      const char* names[3] = {"hit", "max distance", "max steps"};
      for (int r = 0; r < 3; ++r)
        b.swatch(Rgb{{kReasonColors[r][0], kReasonColors[r][1], kReasonColors[r][2]}},
                 fmt::format("{} {:.1f}%", names[r], 100.0 * static_cast<double>(count[r]) / std::max<size_t>(n, 1)));
      break;
    }
    case Aov::Material: {
      std::vector<int> seen;
      for (size_t i = 0; i < n; ++i) {
        int id = static_cast<int>(aov.material[i]);
        if (!is_hit(i)) {
          put(i, rgb(0, 0, 0));
          continue;
        }
        put(i, material_color(id));
        if (std::find(seen.begin(), seen.end(), id) == seen.end()) seen.push_back(id);
      }
      std::sort(seen.begin(), seen.end());
      for (int id : seen) {
        std::string name = id > 1 && id < static_cast<int>(legend.material_names.size()) && !legend.material_names[id].empty()
                               ? legend.material_names[id]
                               : (id == 1 ? "default" : fmt::format("#{}", id));
        b.swatch(material_color(id), name);
      }
      break;
    }
    case Aov::F:
      for (size_t i = 0; i < n; ++i) put(i, f_color(aov.f[i], legend.epsilon));
      b.swatch(rgb(0.15f, 0.8f, 0.15f), "|f|<eps");
      b.swatch(rgb(0.9f, 0.1f, 0.1f), "f<=-eps overshoot");
      b.swatch(rgb(0.1f, 0.2f, 0.9f), "f>=eps");
      b.label(fmt::format("eps {}, log to 1e4 eps", short_number(legend.epsilon)));
      break;
    case Aov::Color:
      for (size_t i = 0; i < n; ++i) {
        const float* c = &aov.color[3 * i];
        auto enc = [](float v) { return std::pow(std::clamp(v != v ? 0.f : v, 0.f, 1.f), 1.f / 2.2f); };
        put(i, rgb(enc(c[0]), enc(c[1]), enc(c[2])));
      }
      b.label("color (linear, shown with gamma 2.2)");
      break;
  }
  return img;
}

std::optional<std::string> write_exr(const std::string& path, const AovImages& aov) {
  const size_t n = static_cast<size_t>(aov.width) * aov.height;
  struct Channel {
    std::string name;
    std::vector<float> data;
  };
  std::vector<Channel> channels;
  auto split3 = [&](const std::vector<float>& src, const char* a, const char* b, const char* c) {
    const char* names[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      Channel ch{names[k], std::vector<float>(n)};
      for (size_t i = 0; i < n; ++i) ch.data[i] = src[3 * i + k];
      channels.push_back(std::move(ch));
    }
  };
  if (aov.has(Aov::Color)) split3(aov.color, "R", "G", "B");
  if (aov.has(Aov::Normal)) split3(aov.normal, "normal.X", "normal.Y", "normal.Z");
  if (aov.has(Aov::Depth)) channels.push_back({"Z", aov.depth});
  if (aov.has(Aov::Steps)) channels.push_back({"steps.Y", aov.steps});
  if (aov.has(Aov::Reason)) channels.push_back({"reason.Y", aov.reason});
  if (aov.has(Aov::Material)) channels.push_back({"material.Y", aov.material});
  if (aov.has(Aov::F)) channels.push_back({"f.Y", aov.f});
  if (channels.empty()) return std::string("no layers to write to ") + path;
  // OpenEXR lists channels in name order.
  std::sort(channels.begin(), channels.end(), [](const Channel& a, const Channel& b) { return a.name < b.name; });

  EXRHeader header;
  InitEXRHeader(&header);
  EXRImage image;
  InitEXRImage(&image);
  const int nc = static_cast<int>(channels.size());
  std::vector<EXRChannelInfo> info(nc);
  std::vector<int> types(nc, TINYEXR_PIXELTYPE_FLOAT);
  std::vector<unsigned char*> ptrs(nc);
  for (int i = 0; i < nc; ++i) {
    std::memset(&info[i], 0, sizeof(EXRChannelInfo));
    std::snprintf(info[i].name, sizeof(info[i].name), "%s", channels[i].name.c_str());
    ptrs[i] = reinterpret_cast<unsigned char*>(channels[i].data.data());
  }
  image.images = ptrs.data();
  image.width = aov.width;
  image.height = aov.height;
  image.num_channels = nc;
  header.num_channels = nc;
  header.channels = info.data();
  header.pixel_types = types.data();
  header.requested_pixel_types = types.data();
  header.compression_type = TINYEXR_COMPRESSIONTYPE_ZIP;
  unsigned char* memory = nullptr;
  const char* err = nullptr;
  size_t size = SaveEXRImageToMemory(&image, &header, &memory, &err);
  if (size == 0) {
    std::string msg = fmt::format("cannot encode {}: {}", path, err ? err : "unknown EXR error");
    if (err) FreeEXRErrorMessage(err);
    return msg;
  }
  auto result = write_file_atomically(path, memory, size);
  std::free(memory);
  return result;
}

const std::vector<float>* ExrChannels::find(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return &data[i];
  return nullptr;
}

std::optional<ExrChannels> read_exr(const std::string& path, std::string* error) {
  EXRVersion version;
  if (ParseEXRVersionFromFile(&version, path.c_str()) != TINYEXR_SUCCESS) {
    *error = path + ": not an OpenEXR file";
    return std::nullopt;
  }
  EXRHeader header;
  InitEXRHeader(&header);
  const char* err = nullptr;
  if (ParseEXRHeaderFromFile(&header, &version, path.c_str(), &err) != TINYEXR_SUCCESS) {
    *error = path + ": " + (err ? err : "bad EXR header");
    if (err) FreeEXRErrorMessage(err);
    return std::nullopt;
  }
  for (int i = 0; i < header.num_channels; ++i)
    if (header.pixel_types[i] == TINYEXR_PIXELTYPE_HALF) header.requested_pixel_types[i] = TINYEXR_PIXELTYPE_FLOAT;
  EXRImage image;
  InitEXRImage(&image);
  if (LoadEXRImageFromFile(&image, &header, path.c_str(), &err) != TINYEXR_SUCCESS) {
    *error = path + ": " + (err ? err : "cannot read EXR pixels");
    if (err) FreeEXRErrorMessage(err);
    FreeEXRHeader(&header);
    return std::nullopt;
  }
  ExrChannels out;
  out.width = image.width;
  out.height = image.height;
  const size_t n = static_cast<size_t>(image.width) * image.height;
  for (int i = 0; i < header.num_channels; ++i) {
    if (header.requested_pixel_types[i] != TINYEXR_PIXELTYPE_FLOAT || image.images == nullptr) continue;
    out.names.emplace_back(header.channels[i].name);
    const float* src = reinterpret_cast<const float*>(image.images[i]);
    out.data.emplace_back(src, src + n);
  }
  FreeEXRImage(&image);
  FreeEXRHeader(&header);
  return out;
}

}  // namespace sdfray
