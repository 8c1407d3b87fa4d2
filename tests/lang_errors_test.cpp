// The scene language's errors, table-driven: every malformed input with its whole expected
// diagnostic (`file:line:col: error: ...`, the source line, the caret line) and exit code, run
// through the library and, for a sample, through the `sdfray` binary. Then deep nesting (each
// input either works or fails with a clear error, never a crash), the bounds on what a scene
// builds, and valid scenes that guard against over-eager errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <algorithm>
#include <filesystem>
#include <set>
#include <unistd.h>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sdfray/lang/evaluate.hpp"
#include "sdfray/lang/parser.hpp"

namespace sdfray {
namespace {

namespace fs = std::filesystem;

struct ErrorCase {
  const char* name;
  const char* source;    // the text of bad.sdfr
  const char* expected;  // the whole formatted diagnostic
  int exit_code;
};

// clang-format off
const ErrorCase kErrorCases[] = {
    {"bad_char",
     "scene = sphere(1) # comment;\n",
     "bad.sdfr:1:19: error: unexpected character `#` (comments start with `//`)\n"
     "    1 | scene = sphere(1) # comment;\n"
     "      |                   ^\n",
     65},
    {"bad_char_ctrl",
     "scene = sphere(1)\x01"";\n",
     "bad.sdfr:1:18: error: unexpected character `\\x01`\n"
     "    1 | scene = sphere(1)?;\n"
     "      |                  ^\n",
     65},
    // Bytes that are not UTF-8 (a binary file) show as `?` in the excerpt, one column each;
    // a well-formed character stays as it is.
    {"bad_char_binary",
     "scene = sphere(1)\xff\xfe;\n",
     "bad.sdfr:1:18: error: unexpected character `\\xff`\n"
     "    1 | scene = sphere(1)??;\n"
     "      |                  ^\n",
     65},
    {"bad_char_utf8",
     "scene = sphere(1)\xc3\xb1 \xed\xa0\x80;\n",
     "bad.sdfr:1:18: error: unexpected character `\\xc3`\n"
     "    1 | scene = sphere(1)\xc3\xb1 ???;\n"
     "      |                  ^\n",
     65},
    {"unterminated_string",
     "material m { texture: image(\"wood.png) }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:29: error: unterminated string: missing the closing `\"`\n"
     "    1 | material m { texture: image(\"wood.png) }\n"
     "      |                             ^\n",
     65},
    {"unterminated_comment",
     "scene = sphere(1); /* never closed\n",
     "bad.sdfr:1:20: error: unterminated comment: `/*` has no closing `*/`\n"
     "    1 | scene = sphere(1); /* never closed\n"
     "      |                    ^~\n",
     65},
    {"number_suffix",
     "scene = box([1, 1, 1]).rotate_y(45rad);\n",
     "bad.sdfr:1:35: error: unexpected `rad` after the number `45` (the only unit is `deg`)\n"
     "    1 | scene = box([1, 1, 1]).rotate_y(45rad);\n"
     "      |                                   ^~~\n",
     65},
    {"number_too_large",
     "scene = sphere(1e999);\n",
     "bad.sdfr:1:16: error: the number `1e999` is too large\n"
     "    1 | scene = sphere(1e999);\n"
     "      |                ^~~~~\n",
     65},
    {"number_too_large_float",
     "scene = sphere(1e39);\n",
     "bad.sdfr:1:16: error: the number `1e39` is too large for a 32-bit float (at most about 3.4e38)\n"
     "    1 | scene = sphere(1e39);\n"
     "      |                ^~~~\n",
     65},
    {"missing_semicolon",
     "let r = 1\n"
     "scene = sphere(r);\n",
     "bad.sdfr:1:10: error: expected `;` after the value of `let`, got `scene`\n"
     "    1 | let r = 1\n"
     "      |          ^\n",
     65},
    {"missing_semicolon_scene",
     "scene = sphere(1)\n",
     "bad.sdfr:1:18: error: expected `;` after the scene's shape, got the end of the file\n"
     "    1 | scene = sphere(1)\n"
     "      |                  ^\n",
     65},
    {"missing_paren",
     "scene = sphere(1;\n",
     "bad.sdfr:1:17: error: expected `,` or `)` in the argument list, got `;`\n"
     "    1 | scene = sphere(1;\n"
     "      |                 ^\n",
     65},
    {"missing_paren_group",
     "scene = (sphere(1) | box([1, 1, 1]);\n",
     "bad.sdfr:1:36: error: expected `)` to close `(`, got `;`\n"
     "    1 | scene = (sphere(1) | box([1, 1, 1]);\n"
     "      |                                    ^\n",
     65},
    {"missing_bracket",
     "scene = box([1, 1, 1);\n",
     "bad.sdfr:1:21: error: expected `,` or `]` in the vector, got `)`\n"
     "    1 | scene = box([1, 1, 1);\n"
     "      |                     ^\n",
     65},
    {"missing_brace",
     "render { width: 100\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:20: error: expected `,` or `}` in the `render` block, got `scene`\n"
     "    1 | render { width: 100\n"
     "      |                    ^\n",
     65},
    {"bad_statement",
     "sphere(1);\n",
     "bad.sdfr:1:1: error: `sphere(...)` on its own is not a statement: write `scene = sphere(...);` for the shape to render, or `let name = sphere(...);` to bind it\n"
     "    1 | sphere(1);\n"
     "      | ^~~~~~\n",
     65},
    {"number_statement",
     "42;\n",
     "bad.sdfr:1:1: error: expected a statement (`scene = ...;`, `let`, `fn`, `render`, `camera`, `view`, `ambient`, `light` or `material`), got the number `42`\n"
     "    1 | 42;\n"
     "      | ^~\n",
     65},
    {"assign_without_let",
     "x = 1;\n"
     "scene = sphere(x);\n",
     "bad.sdfr:1:1: error: `x = ...` is not a statement: write `let x = ...;` to bind a name, or `scene = ...;` for the shape to render\n"
     "    1 | x = 1;\n"
     "      | ^\n",
     65},
    {"unknown_statement",
     "scen = sphere(1);\n",
     "bad.sdfr:1:1: error: unknown statement `scen`; did you mean `scene`?\n"
     "    1 | scen = sphere(1);\n"
     "      | ^~~~\n",
     65},
    {"unknown_statement2",
     "lights { position: [1, 2, 3] }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:1: error: unknown statement `lights`; did you mean `light`?\n"
     "    1 | lights { position: [1, 2, 3] }\n"
     "      | ^~~~~~\n",
     65},
    {"missing_expression",
     "scene = ;\n",
     "bad.sdfr:1:9: error: expected an expression, got `;`\n"
     "    1 | scene = ;\n"
     "      |         ^\n",
     65},
    {"trailing_operator",
     "scene = sphere(1) | ;\n",
     "bad.sdfr:1:21: error: expected an expression, got `;`\n"
     "    1 | scene = sphere(1) | ;\n"
     "      |                     ^\n",
     65},
    {"fn_missing_eq",
     "fn f(x) x;\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:9: error: expected `=` after the parameters of `f`, got `x`\n"
     "    1 | fn f(x) x;\n"
     "      |         ^\n",
     65},
    {"unknown_name",
     "let radius = 1;\n"
     "scene = sphere(radiu);\n",
     "bad.sdfr:2:16: error: unknown name `radiu`; did you mean `radius`?\n"
     "    2 | scene = sphere(radiu);\n"
     "      |                ^~~~~\n",
     65},
    {"unknown_name_nohint",
     "scene = sphere(qqq);\n",
     "bad.sdfr:1:16: error: unknown name `qqq`\n"
     "    1 | scene = sphere(qqq);\n"
     "      |                ^~~\n",
     65},
    {"unknown_function",
     "scene = sphere(1) | sphre(2);\n",
     "bad.sdfr:1:21: error: unknown function `sphre`; did you mean `sphere`?\n"
     "    1 | scene = sphere(1) | sphre(2);\n"
     "      |                     ^~~~~\n",
     65},
    {"unknown_function_method",
     "scene = translate(sphere(1), [1, 0, 0]);\n",
     "bad.sdfr:1:9: error: unknown function `translate`; `translate` is a method: write `shape.translate(...)`\n"
     "    1 | scene = translate(sphere(1), [1, 0, 0]);\n"
     "      |         ^~~~~~~~~\n",
     65},
    {"function_as_value",
     "scene = sphere;\n",
     "bad.sdfr:1:9: error: `sphere` is a function: call it as `sphere(...)`\n"
     "    1 | scene = sphere;\n"
     "      |         ^~~~~~\n",
     65},
    {"unknown_method",
     "scene = sphere(1).translat([1, 0, 0]);\n",
     "bad.sdfr:1:19: error: unknown method `.translat`; did you mean `translate`?\n"
     "    1 | scene = sphere(1).translat([1, 0, 0]);\n"
     "      |                   ^~~~~~~~\n",
     65},
    {"unknown_setting",
     "render { widht: 100 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:10: error: unknown setting `widht` in the `render` block; did you mean `width`?\n"
     "    1 | render { widht: 100 }\n"
     "      |          ^~~~~\n",
     65},
    {"unknown_setting_camera",
     "camera { fov: 50deg, look_at: [0, 0, 0] }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:22: error: unknown setting `look_at` in the `camera` block; the settings are `eye`, `target`, `up`, `fov`\n"
     "    1 | camera { fov: 50deg, look_at: [0, 0, 0] }\n"
     "      |                      ^~~~~~~\n",
     65},
    {"unknown_named_arg",
     "scene = box(size: [1, 1, 1]);\n",
     "bad.sdfr:1:13: error: `box` has no parameter `size`: box(b: vec2) or box(b: vec3)\n"
     "    1 | scene = box(size: [1, 1, 1]);\n"
     "      |             ^~~~\n",
     65},
    {"unknown_named_arg_hint",
     "scene = capsule(a: [0, 0, 0], b: [0, 1, 0], rr: 1);\n",
     "bad.sdfr:1:45: error: `capsule` has no parameter `rr`: capsule(a: vec3, b: vec3, r: number); did you mean `r`?\n"
     "    1 | scene = capsule(a: [0, 0, 0], b: [0, 1, 0], rr: 1);\n"
     "      |                                             ^~\n",
     65},
    {"box_number",
     "scene = box(1);\n",
     "bad.sdfr:1:13: error: `box` takes a vec2 or vec3 half-size as `b`, got a number: box(b: vec2) or box(b: vec3)\n"
     "    1 | scene = box(1);\n"
     "      |             ^\n",
     65},
    {"sphere_vector",
     "scene = sphere([1, 2, 3]);\n",
     "bad.sdfr:1:16: error: `sphere` takes a number radius as `r`, got a vec3: sphere(r: number)\n"
     "    1 | scene = sphere([1, 2, 3]);\n"
     "      |                ^\n",
     65},
    {"too_many_args",
     "scene = sphere(1, 2);\n",
     "bad.sdfr:1:19: error: `sphere` takes 1 argument, got 2: sphere(r: number)\n"
     "    1 | scene = sphere(1, 2);\n"
     "      |                   ^\n",
     65},
    {"missing_arg",
     "scene = torus(1);\n",
     "bad.sdfr:1:9: error: `torus` is missing its argument `r`: torus(R: number, r: number)\n"
     "    1 | scene = torus(1);\n"
     "      |         ^~~~~\n",
     65},
    {"user_fn_count",
     "fn post(h) = capsule([0, 0, 0], [0, h, 0], 0.05);\n"
     "scene = post(1, 2);\n",
     "bad.sdfr:2:17: error: `post` takes 1 argument, got 2: post(h)\n"
     "    2 | scene = post(1, 2);\n"
     "      |                 ^\n",
     65},
    {"union_one",
     "scene = union(sphere(1));\n",
     "bad.sdfr:1:9: error: `union` takes two or more shapes, got 1\n"
     "    1 | scene = union(sphere(1));\n"
     "      |         ^~~~~\n",
     65},
    {"union_2d_3d",
     "scene = sphere(1) | circle(1);\n",
     "bad.sdfr:1:21: error: `|` combines shapes of one dimension: a 3D and a 2D shape\n"
     "    1 | scene = sphere(1) | circle(1);\n"
     "      |                     ^~~~~~\n",
     65},
    {"diff_2d_3d",
     "scene = sphere(1) - circle(1);\n",
     "bad.sdfr:1:19: error: `-` subtracts shapes of one dimension: a 3D and a 2D shape\n"
     "    1 | scene = sphere(1) - circle(1);\n"
     "      |                   ^\n",
     65},
    {"extrude_3d",
     "scene = sphere(1).extrude(1);\n",
     "bad.sdfr:1:19: error: `.extrude` applies to 2D shapes, got a 3D shape\n"
     "    1 | scene = sphere(1).extrude(1);\n"
     "      |                   ^~~~~~~\n",
     65},
    {"translate_vec2_3d",
     "scene = sphere(1).translate([1, 2]);\n",
     "bad.sdfr:1:29: error: `.translate`'s offset of a 3D shape must be a vec3, got a vec2\n"
     "    1 | scene = sphere(1).translate([1, 2]);\n"
     "      |                             ^\n",
     65},
    {"translate_vec3_2d",
     "scene = circle(1).translate([1, 2, 3]);\n",
     "bad.sdfr:1:29: error: `.translate`'s offset of a 2D shape must be a vec2, got a vec3\n"
     "    1 | scene = circle(1).translate([1, 2, 3]);\n"
     "      |                             ^\n",
     65},
    {"epsilon_nan",
     "render { epsilon: 0/0 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:20: error: `epsilon` must be finite, got nan\n"
     "    1 | render { epsilon: 0/0 }\n"
     "      |                    ^\n",
     65},
    {"width_zero",
     "render { width: 0 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:17: error: `width` must be in [1, 16384], got 0\n"
     "    1 | render { width: 0 }\n"
     "      |                 ^\n",
     65},
    {"width_huge",
     "render { width: 100000 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:17: error: `width` must be in [1, 16384], got 100000\n"
     "    1 | render { width: 100000 }\n"
     "      |                 ^~~~~~\n",
     65},
    {"width_fraction",
     "render { width: 100.5 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:17: error: `width` must be a whole number, got 100.5\n"
     "    1 | render { width: 100.5 }\n"
     "      |                 ^~~~~\n",
     65},
    {"epsilon_negative",
     "render { epsilon: -1 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:19: error: `epsilon` must be in (0, 1], got -1\n"
     "    1 | render { epsilon: -1 }\n"
     "      |                   ^\n",
     65},
    {"samples_3",
     "render { samples: 3 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:19: error: `samples` must be a square number (1, 4, 9, 16, ...) for the stratified grid, got 3\n"
     "    1 | render { samples: 3 }\n"
     "      |                   ^\n",
     65},
    {"image_too_big",
     "render { width: 16384, height: 16384 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:1: error: the image of 16384 x 16384 pixels is larger than the limit of 134217728 pixels\n"
     "    1 | render { width: 16384, height: 16384 }\n"
     "      | ^~~~~~\n",
     65},
    {"bad_choice",
     "render { normals: \"centra\" }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:19: error: `normals` must be one of \"forward\", \"central\", \"tetrahedron\", \"exact\", got \"centra\"; did you mean `central`?\n"
     "    1 | render { normals: \"centra\" }\n"
     "      |                   ^~~~~~~~\n",
     65},
    {"duplicate_setting",
     "render { width: 100, width: 200 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:22: error: `width` is set twice in the `render` block\n"
     "    1 | render { width: 100, width: 200 }\n"
     "      |                      ^~~~~\n",
     65},
    {"duplicate_block",
     "render { width: 100 }\n"
     "render { height: 100 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:2:1: error: a second `render` block: give every setting in one block\n"
     "    2 | render { height: 100 }\n"
     "      | ^~~~~~\n",
     65},
    {"duplicate_material",
     "material red { color: [1, 0, 0] }\n"
     "material red { color: [0.9, 0, 0] }\n"
     "scene = sphere(1).material(red);\n",
     "bad.sdfr:2:10: error: `red` is already defined at line 1\n"
     "    2 | material red { color: [0.9, 0, 0] }\n"
     "      |          ^~~\n",
     65},
    {"duplicate_let",
     "let r = 1;\n"
     "let r = 2;\n"
     "scene = sphere(r);\n",
     "bad.sdfr:2:5: error: `r` is already defined at line 1\n"
     "    2 | let r = 2;\n"
     "      |     ^\n",
     65},
    {"let_builtin",
     "let box = 1;\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:5: error: `box` is a built-in function and cannot be redefined\n"
     "    1 | let box = 1;\n"
     "      |     ^~~\n",
     65},
    {"let_constant",
     "let pi = 3;\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:5: error: `pi` is a built-in constant and cannot be redefined\n"
     "    1 | let pi = 3;\n"
     "      |     ^~\n",
     65},
    {"duplicate_scene",
     "scene = sphere(1);\n"
     "scene = sphere(2);\n",
     "bad.sdfr:2:1: error: a second `scene = ...;`: the first is at line 1\n"
     "    2 | scene = sphere(2);\n"
     "      | ^~~~~\n",
     65},
    {"missing_scene",
     "let r = 1;\n",
     "bad.sdfr:2:1: error: the file has no `scene = ...;` statement: nothing to render\n",
     65},
    {"empty_file",
     "",
     "bad.sdfr:1:1: error: the file has no `scene = ...;` statement: nothing to render\n",
     65},
    {"scene_number",
     "scene = 1;\n",
     "bad.sdfr:1:9: error: `scene` must be a shape, got a number\n"
     "    1 | scene = 1;\n"
     "      |         ^\n",
     65},
    {"scene_material",
     "material red { color: [1, 0, 0] }\n"
     "scene = red;\n",
     "bad.sdfr:2:9: error: `scene` must be a shape, got a material\n"
     "    2 | scene = red;\n"
     "      |         ^~~\n",
     65},
    {"symbolic_translate",
     "scene = field(p => sphere(1).translate(p));\n",
     "bad.sdfr:1:40: error: `.translate`'s offset of a 3D shape must be a constant; it cannot depend on the point of a `=>` function\n"
     "    1 | scene = field(p => sphere(1).translate(p));\n"
     "      |                                        ^\n",
     65},
    {"lambda_param_out_of_scope",
     "scene = field(p => length(p) - 1).translate([p.x, 0, 0]);\n",
     "bad.sdfr:1:46: error: unknown name `p`; did you mean `pi`?\n"
     "    1 | scene = field(p => length(p) - 1).translate([p.x, 0, 0]);\n"
     "      |                                              ^\n",
     65},
    {"symbolic_in_lambda",
     "scene = field(p => sphere(p.x));\n",
     "bad.sdfr:1:29: error: `sphere`'s radius `r` must be a constant; it cannot depend on the point of a `=>` function\n"
     "    1 | scene = field(p => sphere(p.x));\n"
     "      |                             ^\n",
     65},
    {"recursion",
     "fn f(x) = f(x);\n"
     "scene = f(1);\n",
     "bad.sdfr:1:11: error: calls nested more than 100 deep (is `f` recursive without end?)\n"
     "    1 | fn f(x) = f(x);\n"
     "      |           ^\n",
     65},
    {"lambda_returns_vector",
     "scene = field(p => p);\n",
     "bad.sdfr:1:20: error: the function given to `field` must return a number (the distance), got a vec3\n"
     "    1 | scene = field(p => p);\n"
     "      |                    ^\n",
     65},
    {"warp_returns_number",
     "scene = sphere(1).warp(p => p.x);\n",
     "bad.sdfr:1:31: error: the function given to `.warp` of a 3D shape must return a vec3, got a number\n"
     "    1 | scene = sphere(1).warp(p => p.x);\n"
     "      |                               ^\n",
     65},
    {"material_number",
     "scene = sphere(1).material(42);\n",
     "bad.sdfr:1:28: error: `.material` takes a material declared with `material NAME { ... }`, got a number\n"
     "    1 | scene = sphere(1).material(42);\n"
     "      |                            ^~\n",
     65},
    {"material_unknown",
     "material red { color: [1, 0, 0] }\n"
     "scene = sphere(1).material(rde);\n",
     "bad.sdfr:2:28: error: unknown name `rde`; did you mean `red`?\n"
     "    2 | scene = sphere(1).material(rde);\n"
     "      |                            ^~~\n",
     65},
    {"texture_missing",
     "material wood { texture: image(\"no-such-texture.png\") }\n"
     "scene = sphere(1).material(wood);\n",
     "bad.sdfr:1:32: error: the texture file \"no-such-texture.png\" is missing or not a file\n"
     "    1 | material wood { texture: image(\"no-such-texture.png\") }\n"
     "      |                                ^~~~~~~~~~~~~~~~~~~~~\n",
     66},
    {"texture_bad",
     "material m { texture: 3 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:23: error: `texture` must be checker(n), stripes(n) or image(\"file.png\"), got a number\n"
     "    1 | material m { texture: 3 }\n"
     "      |                       ^\n",
     65},
    {"vector_5",
     "scene = box([1, 2, 3, 4, 5]);\n",
     "bad.sdfr:1:13: error: a vector has 2, 3 or 4 components, got 5\n"
     "    1 | scene = box([1, 2, 3, 4, 5]);\n"
     "      |             ^\n",
     65},
    {"vector_1",
     "scene = box([1]);\n",
     "bad.sdfr:1:13: error: a vector has 2, 3 or 4 components, got 1 (write the number without brackets)\n"
     "    1 | scene = box([1]);\n"
     "      |             ^\n",
     65},
    {"vector_empty",
     "scene = box([]);\n",
     "bad.sdfr:1:13: error: an empty vector `[]`: vectors have 2, 3 or 4 components\n"
     "    1 | scene = box([]);\n"
     "      |             ^\n",
     65},
    {"shape_plus",
     "scene = sphere(1) + sphere(2);\n",
     "bad.sdfr:1:19: error: `+` does not apply to shapes: combine them with `|` (union), `&` (intersection) or `-` (difference)\n"
     "    1 | scene = sphere(1) + sphere(2);\n"
     "      |                   ^\n",
     65},
    {"shape_times_number",
     "scene = sphere(1) * 2;\n",
     "bad.sdfr:1:19: error: `*` between a 3D shape and a number: shapes are changed by methods such as `.translate(...)` or `.round(...)`\n"
     "    1 | scene = sphere(1) * 2;\n"
     "      |                   ^\n",
     65},
    {"negate_shape",
     "scene = -sphere(1);\n",
     "bad.sdfr:1:9: error: cannot negate a shape: use `a - b` to subtract one shape from another\n"
     "    1 | scene = -sphere(1);\n"
     "      |         ^\n",
     65},
    {"bad_swizzle",
     "scene = field(p => p.q - 1);\n",
     "bad.sdfr:1:22: error: `.q` is not a component: use x, y, z, w (or r, g, b, a)\n"
     "    1 | scene = field(p => p.q - 1);\n"
     "      |                      ^\n",
     65},
    {"swizzle_out_of_range",
     "scene = field2d(p => p.z - 1);\n",
     "bad.sdfr:1:24: error: `.z` reads component `z` of a vec2\n"
     "    1 | scene = field2d(p => p.z - 1);\n"
     "      |                        ^\n",
     65},
    {"shape_member",
     "scene = sphere(1).x;\n",
     "bad.sdfr:1:19: error: a shape has no component `x`; methods are called with parentheses, as in `.translate([1, 0, 0])`\n"
     "    1 | scene = sphere(1).x;\n"
     "      |                   ^\n",
     65},
    {"vec_size_mismatch",
     "scene = field(p => length(p - [1, 2]) - 1);\n",
     "bad.sdfr:1:29: error: `-` between vectors of different sizes: a vec3 and a vec2\n"
     "    1 | scene = field(p => length(p - [1, 2]) - 1);\n"
     "      |                             ^\n",
     65},
    {"ambient_range",
     "ambient 2\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:9: error: `ambient` must be in [0, 1], got 2\n"
     "    1 | ambient 2\n"
     "      |         ^\n",
     65},
    {"light_both",
     "light { position: [1, 2, 3], direction: [0, -1, 0] }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:1: error: a light has a `position` or a `direction`, not both\n"
     "    1 | light { position: [1, 2, 3], direction: [0, -1, 0] }\n"
     "      | ^~~~~\n",
     65},
    {"camera_eye_vec2",
     "camera { eye: [0, 1] }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:15: error: `eye` must be a vec3, got a vec2\n"
     "    1 | camera { eye: [0, 1] }\n"
     "      |               ^\n",
     65},
    {"twist_2d",
     "scene = circle(1).twist(2);\n",
     "bad.sdfr:1:19: error: `.twist` applies to 3D shapes, got a 2D shape\n"
     "    1 | scene = circle(1).twist(2);\n"
     "      |                   ^~~~~\n",
     65},
    {"named_twice",
     "scene = torus(1, R: 2);\n",
     "bad.sdfr:1:18: error: `R` is given twice in the call to `torus`\n"
     "    1 | scene = torus(1, R: 2);\n"
     "      |                  ^\n",
     65},
    {"rotate_3d_one_arg",
     "scene = box([1, 1, 1]).rotate(45deg);\n",
     "bad.sdfr:1:24: error: `.rotate` is missing its argument `angle`: .rotate(axis: vec3, angle: number) of a 3D shape\n"
     "    1 | scene = box([1, 1, 1]).rotate(45deg);\n"
     "      |                        ^~~~~~\n",
     65},
    {"fn_duplicate_param",
     "fn f(a, a) = sphere(a);\n"
     "scene = f(1, 2);\n",
     "bad.sdfr:1:9: error: the parameter `a` is named twice\n"
     "    1 | fn f(a, a) = sphere(a);\n"
     "      |         ^\n",
     65},
    {"call_number",
     "let r = 1;\n"
     "scene = r(2);\n",
     "bad.sdfr:2:9: error: `r` is a number, not a function\n"
     "    2 | scene = r(2);\n"
     "      |         ^\n",
     65},
    {"method_on_number",
     "let r = 1;\n"
     "scene = r.translate([1, 0, 0]);\n",
     "bad.sdfr:2:11: error: `.translate` is a method of shapes, got a number\n"
     "    2 | scene = r.translate([1, 0, 0]);\n"
     "      |           ^~~~~~~~~\n",
     65},
    {"rounded_box_radii_type",
     "scene = rounded_box([1, 0.5], 0.1);\n",
     "bad.sdfr:1:31: error: `rounded_box` takes a vec4 corner radii as `r`, got a number: rounded_box(b: vec2, r: vec4)\n"
     "    1 | scene = rounded_box([1, 0.5], 0.1);\n"
     "      |                               ^~~\n",
     65},
    {"rounded_box_five_args",
     "scene = rounded_box([1, 0.6], 0.1, 0.2, 0.3, 0.5);\n",
     "bad.sdfr:1:36: error: `rounded_box` takes 2 arguments, got 5: rounded_box(b: vec2, r: vec4)\n"
     "    1 | scene = rounded_box([1, 0.6], 0.1, 0.2, 0.3, 0.5);\n"
     "      |                                    ^~~\n",
     65},
    {"smooth_bad_kernel",
     "scene = smooth_union(sphere(1), box([1, 1, 1]), 0.5, kernel: \"cubic\");\n",
     "bad.sdfr:1:54: error: `smooth_union`'s `kernel` must be one of \"poly\", \"exp\", \"root\", got \"cubic\"\n"
     "    1 | scene = smooth_union(sphere(1), box([1, 1, 1]), 0.5, kernel: \"cubic\");\n"
     "      |                                                      ^~~~~~\n",
     65},
    {"elongate_bad_form",
     "scene = sphere(1).elongate([1, 0, 0], \"long\");\n",
     "bad.sdfr:1:39: error: `.elongate`'s `form` must be one of \"clamp\", \"exact\", got \"long\"\n"
     "    1 | scene = sphere(1).elongate([1, 0, 0], \"long\");\n"
     "      |                                       ^~~~~~\n",
     65},
    {"smooth_negative_k",
     "scene = smooth_union(sphere(1), box([1, 1, 1]), -1);\n",
     "bad.sdfr:1:49: error: `smooth_union`'s blend width `k` must be >= 0, got -1\n"
     "    1 | scene = smooth_union(sphere(1), box([1, 1, 1]), -1);\n"
     "      |                                                 ^\n",
     65},
    {"ternary_shape_symbolic",
     "scene = field(p => p.x > 0 ? sphere(1) : 2);\n",
     "bad.sdfr:1:28: error: a condition on the point chooses between two numbers or vectors of one size, got a 3D shape and a number\n"
     "    1 | scene = field(p => p.x > 0 ? sphere(1) : 2);\n"
     "      |                            ^\n",
     65},
    {"plane_zero",
     "scene = plane([0, 0, 0], 0);\n",
     "bad.sdfr:1:15: error: `plane`'s normal `n` must not be the zero vector\n"
     "    1 | scene = plane([0, 0, 0], 0);\n"
     "      |               ^\n",
     65},
    {"scale_zero",
     "scene = sphere(1).scale(0);\n",
     "bad.sdfr:1:25: error: `.scale`'s factor must be > 0, got 0\n"
     "    1 | scene = sphere(1).scale(0);\n"
     "      |                         ^\n",
     65},
    {"negative_radius",
     "scene = sphere(-1);\n",
     "bad.sdfr:1:16: error: `sphere`'s radius `r` must be >= 0, got -1\n"
     "    1 | scene = sphere(-1);\n"
     "      |                ^\n",
     65},
    {"negative_half_size",
     "scene = box([1, -1, 1]);\n",
     "bad.sdfr:1:13: error: `box`'s half-size `b` must be >= 0, got a negative component\n"
     "    1 | scene = box([1, -1, 1]);\n"
     "      |             ^\n",
     65},
    {"scale_subnormal",
     "scene = sphere(1).scale(1e-40);\n",
     "bad.sdfr:1:25: error: `.scale`'s factor must be in [1e-30, 1e30], got 1e-40\n"
     "    1 | scene = sphere(1).scale(1e-40);\n"
     "      |                         ^~~~~\n",
     65},
    {"fn_reserved_t",
     "fn t(x) = x;\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:4: error: `t` is a built-in constant and cannot be redefined\n"
     "    1 | fn t(x) = x;\n"
     "      |    ^\n",
     65},
    {"compare_vectors",
     "scene = field(p => p < 1 ? 1 : 2);\n",
     "bad.sdfr:1:22: error: `<` compares numbers, got a vec3 and a number\n"
     "    1 | scene = field(p => p < 1 ? 1 : 2);\n"
     "      |                      ^\n",
     65},
    {"lambda_arg_name",
     "scene = sphere(1) | field(p => p.x, lipschitz: 0);\n",
     "bad.sdfr:1:37: error: `field`'s `lipschitz` must be > 0, got 0\n"
     "    1 | scene = sphere(1) | field(p => p.x, lipschitz: 0);\n"
     "      |                                     ^~~~~~~~~\n",
     65},
    {"relaxation_string",
     "render { relaxation: \"fast\" }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:22: error: `relaxation` must be \"auto\" or a number in (0, 1], got \"fast\"\n"
     "    1 | render { relaxation: \"fast\" }\n"
     "      |                      ^~~~~~\n",
     65},
    {"relaxation_zero",
     "render { relaxation: 0 }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:22: error: `relaxation` must be in (0, 1], got 0\n"
     "    1 | render { relaxation: 0 }\n"
     "      |                      ^\n",
     65},
    {"projection_bad",
     "material m { projection: planr }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:26: error: `projection` must be one of \"planar\", \"cylindrical\", \"spherical\", \"triplanar\", got \"planr\"; did you mean `planar`?\n"
     "    1 | material m { projection: planr }\n"
     "      |                          ^~~~~\n",
     65},
    {"list_vector_mix",
     "scene = polygon([[0, 0], 1]);\n",
     "bad.sdfr:1:26: error: a list holds vectors, got a number\n"
     "    1 | scene = polygon([[0, 0], 1]);\n"
     "      |                          ^\n",
     65},
    {"lambda_wrong_arg",
     "scene = sphere(1).warp(3);\n",
     "bad.sdfr:1:24: error: `.warp` takes a function of the point, such as `p => length(p) - 1`, got a number\n"
     "    1 | scene = sphere(1).warp(3);\n"
     "      |                        ^\n",
     65},
    {"tab_line",
     "\tscene = sphre(1);\n",
     "bad.sdfr:1:10: error: unknown function `sphre`; did you mean `sphere`?\n"
     "    1 | \tscene = sphre(1);\n"
     "      | \t        ^~~~~\n",
     65},
    {"named_arg_glsl",
     "scene = sphere(abs(x: 1));\n",
     "bad.sdfr:1:20: error: `abs` takes its arguments by position, not by name: drop `x:`\n"
     "    1 | scene = sphere(abs(x: 1));\n"
     "      |                    ^\n",
     65},
    {"comparison_chain",
     "scene = field(p => 0 < p.x < 1 ? 1 : 2);\n",
     "bad.sdfr:1:28: error: comparisons do not chain: `a < b < c` is not allowed; put parentheses around the first comparison\n"
     "    1 | scene = field(p => 0 < p.x < 1 ? 1 : 2);\n"
     "      |                            ^\n",
     65},
    {"missing_expression_eof",
     "scene = sphere(1) |",
     "bad.sdfr:1:20: error: expected an expression, got the end of the file\n"
     "    1 | scene = sphere(1) |\n"
     "      |                    ^\n",
     65},
    {"unknown_setting_list",
     "render { colour: [1, 1, 1] }\n"
     "scene = sphere(1);\n",
     "bad.sdfr:1:10: error: unknown setting `colour` in the `render` block; the settings are `width`, `height`, `epsilon`, `max_distance`, `max_steps`, `relaxation`, `hit`, `normals`, `normal_h`, `shadows`, `shadow_push`, `shadow_softness`, `background`, `samples`, `gamma`, `style`, `march`, `omega`, `ao`, `fog`\n"
     "    1 | render { colour: [1, 1, 1] }\n"
     "      |          ^~~~~~\n",
     65},
    {"lambda_named_call",
     "let f = p => p.x;\n"
     "scene = field(p => f(q: p));\n",
     "bad.sdfr:2:20: error: a `=>` function takes positional arguments only\n"
     "    2 | scene = field(p => f(q: p));\n"
     "      |                    ^\n",
     65},
    {"fn_recursion_deep",
     "fn f(n) = n <= 0 ? sphere(1) : f(n - 1).translate([0, 0, 0]);\n"
     "scene = f(150);\n",
     "bad.sdfr:1:32: error: calls nested more than 100 deep (is `f` recursive without end?)\n"
     "    1 | fn f(n) = n <= 0 ? sphere(1) : f(n - 1).translate([0, 0, 0]);\n"
     "      |                                ^\n",
     65},
    {"crlf",
     "let r = 1;\r\n"
     "scene = sphere(q);\r\n",
     "bad.sdfr:2:16: error: unknown name `q`; did you mean `r`?\n"
     "    2 | scene = sphere(q);\n"
     "      |                ^\n",
     65},
};
// clang-format on

std::string repeat(const std::string& s, int n) {
  std::string out;
  out.reserve(s.size() * n);
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory for one test's files.
fs::path temp_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.') c = '_';
  fs::path dir = fs::temp_directory_path() / ("sdfray_lang_tests_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

struct CliResult {
  int status = -1;  // the exit status, or -1 when it did not exit normally (a crash)
  std::string out, err;
};

// Runs `sdfray ARGS` in `dir` with `input` on stdin.
CliResult run_cli(const fs::path& dir, const std::string& args, const std::string& input = "") {
  write_file(dir / "stdin.txt", input);
  std::string cmd = "cd " + shell_quote(dir.string()) + " && " + shell_quote(SDFRAY_BINARY) + " " + args +
                    " < stdin.txt > stdout.txt 2> stderr.txt";
  int rc = std::system(cmd.c_str());
  CliResult r;
  if (rc != -1 && WIFEXITED(rc)) r.status = WEXITSTATUS(rc);
  r.out = read_file(dir / "stdout.txt");
  r.err = read_file(dir / "stderr.txt");
  return r;
}

const ErrorCase& find_case(const std::string& name) {
  for (const ErrorCase& c : kErrorCases)
    if (name == c.name) return c;
  ADD_FAILURE() << "no error case " << name;
  return kErrorCases[0];
}

// ---- the table, through the library ------------------------------------------------------------

class LangError : public ::testing::TestWithParam<ErrorCase> {};

TEST_P(LangError, Library) {
  const ErrorCase& c = GetParam();
  LoadResult r = load_scene_text("bad.sdfr", c.source);
  ASSERT_FALSE(r.scene.has_value()) << "the scene loaded:\n" << c.source;
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(r.error->format(), c.expected) << "for\n" << c.source;
  EXPECT_EQ(r.error->exit_code, c.exit_code);
}

INSTANTIATE_TEST_SUITE_P(Table, LangError, ::testing::ValuesIn(kErrorCases),
                         [](const ::testing::TestParamInfo<ErrorCase>& p) { return std::string(p.param.name); });

TEST(LangErrorTable, IsLargeAndNamesAreUnique) {
  std::set<std::string> names;
  for (const ErrorCase& c : kErrorCases) EXPECT_TRUE(names.insert(c.name).second) << c.name;
  EXPECT_GE(names.size(), 45u);
}

// ---- a sample of the table, through the binary -------------------------------------------------

TEST(LangErrorCli, SceneFiles) {
  const char* sample[] = {"bad_char",      "unterminated_string", "missing_semicolon", "assign_without_let",
                          "unknown_function", "box_number",       "union_2d_3d",       "width_huge",
                          "samples_3",     "missing_scene",       "recursion",         "material_number",
                          "texture_missing", "crlf"};
  fs::path dir = temp_dir();
  for (const char* name : sample) {
    const ErrorCase& c = find_case(name);
    write_file(dir / "bad.sdfr", c.source);
    CliResult r = run_cli(dir, "eval bad.sdfr", "0 0 0\n");
    EXPECT_EQ(r.status, c.exit_code) << name;
    EXPECT_EQ(r.err, c.expected) << name;
    EXPECT_EQ(r.out, "") << name;
  }
}

TEST(LangErrorCli, Expressions) {
  fs::path dir = temp_dir();
  CliResult r = run_cli(dir, "eval -e 'torus(1, 0.25'", "1 0 0\n");
  EXPECT_EQ(r.status, 65);
  EXPECT_EQ(r.err,
            "<expr>:1:14: error: expected `,` or `)` in the argument list, got the end of the expression\n"
            "    1 | torus(1, 0.25\n"
            "      |              ^\n");
  r = run_cli(dir, "eval -e 'box(1)'", "1 0 0\n");
  EXPECT_EQ(r.status, 65);
  EXPECT_EQ(r.err,
            "<expr>:1:5: error: `box` takes a vec2 or vec3 half-size as `b`, got a number: box(b: vec2) or "
            "box(b: vec3)\n"
            "    1 | box(1)\n"
            "      |     ^\n");
  r = run_cli(dir, "eval -e 'sphere(1) | circle(1)'", "1 0 0\n");
  EXPECT_EQ(r.status, 65);
  EXPECT_EQ(r.err,
            "<expr>:1:13: error: `|` combines shapes of one dimension: a 3D and a 2D shape\n"
            "    1 | sphere(1) | circle(1)\n"
            "      |             ^~~~~~\n");
  r = run_cli(dir, "eval -e '1 + 2'", "1 0 0\n");
  EXPECT_EQ(r.status, 65);
  EXPECT_EQ(r.err,
            "<expr>:1:3: error: the expression must be a shape, got a number\n"
            "    1 | 1 + 2\n"
            "      |   ^\n");
  r = run_cli(dir, "eval -e 'torus(1, 0.25)'", "1 0 0\n");  // and the valid one
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "-0.25 -\n");
}

// Points are decimal numbers as the scene language writes them, finite in float, separated
// by spaces or by one comma each: no hex, no infinity, no empty field between two commas.
TEST(LangErrorCli, PointsAreDecimalAndFinite) {
  fs::path dir = temp_dir();
  CliResult ok = run_cli(dir, "eval -e 'sphere(1)'", "1 0 0\n2,0,0\n.5, -0., +3e-1\n1e-50 0 0\n");
  EXPECT_EQ(ok.status, 0) << ok.err;
  EXPECT_EQ(ok.out, "0 -\n1 -\n-0.416904807 -\n-1 -\n");
  // (And a NUL, which would have ended the line's text: what follows it passed unread.)
  const std::vector<std::string> bads = {"1e40 0 0", "0x10 0 0", "1,,2,3", "1 2 3,", ",1 2 3", "inf 0 0", "nan 0 0",
                                         "1 2 3 4", "1e 0 0", std::string("1 2 3\0junk", 10), std::string("\0abc", 4)};
  for (const std::string& bad : bads) {
    CliResult r = run_cli(dir, "eval -e 'sphere(1)'", bad + "\n");
    EXPECT_EQ(r.status, 65) << bad;
    EXPECT_EQ(r.err.substr(0, r.err.find('\n')),
              "<stdin>:1:1: error: expected a point of 3 decimal numbers (x y z), finite in float, separated by spaces "
              "or commas")
        << bad;
  }
}

TEST(LangErrorCli, MissingSceneFile) {
  fs::path dir = temp_dir();
  CliResult r = run_cli(dir, "eval no-such-scene.sdfr", "0 0 0\n");
  EXPECT_EQ(r.status, 66);
  EXPECT_EQ(r.err, "no-such-scene.sdfr: error: cannot open the file (missing or unreadable)\n");
}

TEST(LangErrorCli, TextureBesideTheSceneIsFound) {
  // A texture is looked up beside the scene file; missing there, it is exit 66.
  fs::path dir = temp_dir();
  fs::create_directories(dir / "sub");
  write_file(dir / "sub" / "s.sdfr",
             "material wood { texture: image(\"wood.png\") }\nscene = sphere(1).material(wood);\n");
  CliResult r = run_cli(dir, "eval sub/s.sdfr", "0 0 0\n");
  EXPECT_EQ(r.status, 66);
  EXPECT_EQ(r.err,
            "sub/s.sdfr:1:32: error: the texture file \"sub/wood.png\" is missing or not a file\n"
            "    1 | material wood { texture: image(\"wood.png\") }\n"
            "      |                                ^~~~~~~~~~\n");
}

// ---- deep nesting --------------------------------------------------------------------------------

constexpr int kDeep = 10000;

// The first line of a diagnostic.
std::string headline(const Diagnostic& d) {
  std::string f = d.format();
  return f.substr(0, f.find('\n'));
}

struct DeepCase {
  const char* name;
  std::string source;
  const char* error;  // the headline of the expected error, or nullptr when the scene works
};

std::vector<DeepCase> deep_cases() {
  const int n = kDeep;
  return {
      {"parens", "scene = sphere(" + repeat("(", n) + "1" + repeat(")", n) + ");\n",
       "deep.sdfr:1:271: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"nested_abs", "scene = sphere(" + repeat("abs(", n) + "1" + repeat(")", n) + ");\n",
       "deep.sdfr:1:1036: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"nested_union", "scene = " + repeat("union(sphere(1), ", n) + "sphere(1)" + repeat(")", n) + ";\n",
       "deep.sdfr:1:4340: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"union_chain", "scene = sphere(1)" + repeat(" | sphere(1)", n) + ";\n", nullptr},
      {"intersection_chain", "scene = sphere(1)" + repeat(" & sphere(1)", n) + ";\n", nullptr},
      {"method_chain", "scene = sphere(1)" + repeat(".translate([0,0,0])", n) + ";\n",
       "deep.sdfr:1:4845: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"plus_chain", "scene = sphere(1" + repeat(" + 1", n) + ");\n",
       "deep.sdfr:1:1038: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"minus_chain", "scene = sphere(1)" + repeat(" - sphere(0.5)", n) + ";\n",
       "deep.sdfr:1:3575: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"negations", "scene = sphere(" + repeat("-", n) + "1);\n",
       "deep.sdfr:1:270: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"brackets", "scene = sphere(" + repeat("[", n) + "1" + repeat("]", n) + ");\n",
       "deep.sdfr:1:271: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"lambdas", "scene = field(" + repeat("p => ", n) + "1);\n",
       "deep.sdfr:1:1290: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      {"ternaries", "scene = sphere(" + repeat("1 ? ", n) + "1" + repeat(" : 1", n) + ");\n",
       "deep.sdfr:1:1036: error: expression nested too deeply (more than 256 levels): split it into parts "
       "with `let`"},
      // Just inside the bound: 200 levels of parentheses work.
      {"parens_200", "scene = sphere(" + repeat("(", 200) + "1" + repeat(")", 200) + ");\n", nullptr},
  };
}

TEST(LangDeep, Library) {
  for (const DeepCase& c : deep_cases()) {
    LoadResult r = load_scene_text("deep.sdfr", c.source);
    if (!c.error) {
      EXPECT_TRUE(r.scene.has_value()) << c.name << ": " << (r.error ? r.error->format() : "");
      continue;
    }
    ASSERT_TRUE(r.error.has_value()) << c.name;
    EXPECT_EQ(headline(*r.error), c.error) << c.name;
    EXPECT_EQ(r.error->exit_code, 65) << c.name;
    // The excerpt of a 50,000-character line is a window around the caret.
    std::string f = r.error->format();
    EXPECT_LT(f.size(), 600u) << c.name << ":\n" << f;
    EXPECT_EQ(std::count(f.begin(), f.end(), '\n'), 3) << c.name;
  }
}

TEST(LangDeep, Cli) {
  fs::path dir = temp_dir();
  for (const DeepCase& c : deep_cases()) {
    write_file(dir / "deep.sdfr", c.source);
    CliResult r = run_cli(dir, "eval deep.sdfr", "0 0 0\n2 0 0\n");
    if (!c.error) {
      EXPECT_EQ(r.status, 0) << c.name << ": " << r.err;
      EXPECT_EQ(r.out, "-1 -\n1 -\n") << c.name;
      continue;
    }
    EXPECT_EQ(r.status, 65) << c.name;
    EXPECT_EQ(r.err.substr(0, r.err.find('\n')), c.error) << c.name;
  }
}

TEST(LangDeep, WindowedExcerpt) {
  // The caret stays under the culprit in the window.
  std::string src = "scene = sphere(1)" + repeat(" | sphere(1)", 100) + " | sphre(1)" + repeat(" | sphere(1)", 100) + ";\n";
  LoadResult r = load_scene_text("long.sdfr", src);
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(r.error->format(),
            "long.sdfr:1:1221: error: unknown function `sphre`; did you mean `sphere`?\n"
            "    1 | ...| sphere(1) | sphere(1) | sphere(1) | sphere(1) | sphre(1) | sphere(1) | sphere(1) | "
            "sphere(1) | sph...\n"
            "      |                                                      ^~~~~\n");
}

// ---- bounds on what a scene builds -------------------------------------------------------------

TEST(LangBounds, SharedShapesExpandedAreBounded) {
  // 60 names, each used twice: a graph of 120 nodes that lowering would walk as 2^60.
  std::string src = "let a0 = sphere(1);\n";
  for (int i = 1; i < 60; ++i)
    src += "let a" + std::to_string(i) + " = a" + std::to_string(i - 1) + " | a" + std::to_string(i - 1) +
           ".translate([0.1, 0, 0]);\n";
  src += "scene = a59;\n";
  LoadResult r = load_scene_text("dag.sdfr", src);
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(r.error->format(),
            "dag.sdfr:61:9: error: the shape is too large: it expands to more than 1000000 nodes (a shape used "
            "in several places counts once for each use)\n"
            "   61 | scene = a59;\n"
            "      |         ^~~\n");
}

TEST(LangBounds, DeepShapeThroughLetsIsBounded) {
  // Each statement is shallow, but the graph is 100,000 levels deep.
  std::string src = "let a0 = sphere(1);\n";
  for (int i = 1; i < 100000; ++i)
    src += "let a" + std::to_string(i) + " = a" + std::to_string(i - 1) + ".translate([0, 0, 0]);\n";
  src += "scene = a99999;\n";
  LoadResult r = load_scene_text("deep.sdfr", src);
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(r.error->format(),
            "deep.sdfr:100001:9: error: the shape is nested more than 4096 levels deep\n"
            "100001 | scene = a99999;\n"
            "       |         ^~~~~~\n");
  fs::path dir = temp_dir();
  write_file(dir / "deep.sdfr", src);
  CliResult c = run_cli(dir, "eval deep.sdfr", "0 0 0\n");
  EXPECT_EQ(c.status, 65);
  EXPECT_EQ(c.err, r.error->format());
}

TEST(LangBounds, DeepShapeThroughRecursionIsBounded) {
  std::string src = "fn f(n) = n <= 0 ? sphere(1) : f(n - 1)" + repeat(".translate([0, 0, 0])", 250) +
                    ";\nscene = f(99);\n";
  LoadResult r = load_scene_text("deep.sdfr", src);
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(headline(*r.error), "deep.sdfr:2:9: error: the shape is nested more than 4096 levels deep");
  fs::path dir = temp_dir();
  write_file(dir / "deep.sdfr", src);
  CliResult c = run_cli(dir, "eval deep.sdfr", "0 0 0\n");
  EXPECT_EQ(c.status, 65);
}

TEST(LangBounds, TooManyShapeNodesHasAPlace) {
  LoadResult r = load_scene_text("big.sdfr", "fn f(n) = n <= 0 ? sphere(1) : f(n - 1) | f(n - 1);\nscene = f(25);\n");
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(r.error->format(),
            "big.sdfr:2:9: error: the scene builds more than 1000000 shape nodes\n"
            "    2 | scene = f(25);\n"
            "      |         ^\n");
}

TEST(LangBounds, TooManyExpressionNodesHasAPlace) {
  std::string src = "let a0 = p => length(p) - 1;\n";
  for (int i = 1; i < 40; ++i)
    src += "let a" + std::to_string(i) + " = p => a" + std::to_string(i - 1) + "(p) + a" + std::to_string(i - 1) + "(p);\n";
  src += "scene = field(a39);\n";
  LoadResult r = load_scene_text("expr.sdfr", src);
  ASSERT_TRUE(r.error.has_value());
  EXPECT_EQ(headline(*r.error), "expr.sdfr:41:9: error: the scene builds more than 2000000 expression nodes");
}

TEST(LangBounds, JustInsideTheBoundsWorks) {
  // 99 nested calls and a graph 4000 levels deep load.
  EXPECT_TRUE(load_scene_text("ok.sdfr", "fn f(n) = n <= 0 ? sphere(1) : f(n - 1).translate([0, 0, 0]);\n"
                                         "scene = f(99);\n"));
  std::string src = "let a0 = sphere(1);\n";
  for (int i = 1; i < 40; ++i)
    src += "let a" + std::to_string(i) + " = a" + std::to_string(i - 1) + repeat(".translate([0, 0, 0])", 100) + ";\n";
  src += "scene = a39;\n";
  LoadResult r = load_scene_text("ok.sdfr", src);
  EXPECT_TRUE(r.scene.has_value()) << (r.error ? r.error->format() : "");
}

TEST(LangBounds, DeepestAllowedShapeRunsInTheCli) {
  // A graph just inside kMaxShapeDepth (4096) must compile and evaluate, not overflow the stack.
  std::string src = "let a0 = sphere(1);\n";
  for (int i = 1; i < 41; ++i)
    src += "let a" + std::to_string(i) + " = a" + std::to_string(i - 1) + repeat(".translate([0, 0, 0])", 100) + ";\n";
  src += "scene = a40" + repeat(".translate([0, 0, 0])", 95) + ";\n";  // 1 + 4000 + 95 levels
  fs::path dir = temp_dir();
  write_file(dir / "deep.sdfr", src);
  CliResult c = run_cli(dir, "eval deep.sdfr", "0 0 0\n");
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_EQ(c.out, "-1 -\n");
}

// ---- valid scenes --------------------------------------------------------------------------------

void expect_loads(const std::string& name, const std::string& text) {
  LoadResult r = load_scene_text(name, text);
  EXPECT_TRUE(r.scene.has_value()) << name << ":\n" << (r.error ? r.error->format() : "") << "\n" << text;
}

TEST(LangValid, ThesisBench) {
  const std::string path = std::string(SDFRAY_SHARED_DIR) + "/bench/thesis/thesis.sdfr";
  ASSERT_TRUE(fs::exists(path)) << path;
  LoadResult r = load_scene_file(path);
  ASSERT_TRUE(r.scene.has_value()) << r.error->format();
  EXPECT_EQ(r.scene->dim, 3);
  EXPECT_EQ(r.scene->render.width, 1280);
  EXPECT_EQ(r.scene->lights.size(), 2u);
}

TEST(LangValid, LanguageMdExample) {
  // The example at the top of LANGUAGE.md, verbatim.
  const char* text = R"(// thesis.sdfr: a box minus a sphere on a floor, two lights, hard shadows
render { width: 800, height: 450, epsilon: 0.001, max_distance: 100, max_steps: 256 }
camera { eye: [0, 1.5, -4], target: [0, 0.4, 0], fov: 50deg }
ambient 0.1
light { position: [3, 5, -2], color: [1, 1, 1] }
light { position: [-4, 3, -1], intensity: 0.4 }

material ground { color: [0.8, 0.8, 0.8], texture: checker(8), projection: planar }
material red   { color: [0.9, 0.2, 0.2], specular: 0.6, shininess: 5 }   // h_k(x) = x^(2^5)

let r = 0.3;
fn post(h) = capsule([0, 0, 0], [0, h, 0], 0.05);

scene = plane([0, 1, 0], 0).material(ground)
      | (box([r, r, r]).rotate_y(45deg) - sphere(0.3).translate([0.4, 0.15, 0])).material(red)
      | post(1.2).translate([1, 0, 0.5])
      | box([0.15, 0.5, 0.15]).twist(4).translate([-1.2, 0.5, 0]);
)";
  LoadResult r = load_scene_text("thesis.sdfr", text);
  ASSERT_TRUE(r.scene.has_value()) << r.error->format();
  EXPECT_EQ(r.scene->dim, 3);
  fs::path dir = temp_dir();
  write_file(dir / "thesis.sdfr", text);
  CliResult c = run_cli(dir, "eval thesis.sdfr", "0 -1 0\n");
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_EQ(c.out, "-1 ground\n");
}

TEST(LangValid, RepositoryExamples) {
  for (const auto& e : fs::recursive_directory_iterator(std::string(SDFRAY_SOURCE_DIR) + "/examples")) {
    if (e.path().extension() != ".sdfr") continue;
    LoadResult r = load_scene_file(e.path().string());
    EXPECT_TRUE(r.scene.has_value()) << e.path() << ": " << (r.error ? r.error->format() : "");
  }
}

TEST(LangValid, NearTheErrors) {
  // Each is one step away from an error in the table, on the valid side.
  expect_loads("a.sdfr", "scene = sphere(1);");  // no final newline
  expect_loads("a.sdfr", "scene = sphere(1); // comment\n/* block\ncomment */\n");
  expect_loads("a.sdfr", "scene = box(b: [1, 1, 1]) | box([1, 2, 3]).rotate([0, 1, 0], 45deg);\n");
  expect_loads("a.sdfr", "scene = box([1, 2]).extrude(0.5) | circle(1).revolve(2);\n");
  expect_loads("a.sdfr", "scene = capsule(a: [0, 0, 0], b: [0, 1, 0], r: 1);\n");
  expect_loads("a.sdfr", "render { width: 1, height: 1, epsilon: 1, samples: 4 }\nscene = sphere(1);\n");
  expect_loads("a.sdfr", "render { width: 16384, height: 8192 }\nscene = sphere(1);\n");  // exactly 2^27
  expect_loads("a.sdfr", "render { normals: central, shadows: \"soft\", hit: positive }\nscene = sphere(1);\n");
  expect_loads("a.sdfr", "material red { color: [1, 0, 0] }\nmaterial blue { color: [0, 0, 1] }\n"
                         "scene = sphere(1).material(red) | box([1, 1, 1]).material(blue);\n");
  expect_loads("a.sdfr", "material m { texture: stripes(4), projection: triplanar }\nscene = sphere(1).material(m);\n");
  expect_loads("a.sdfr", "let r = 1;\nfn f(x) = sphere(x * r);\nscene = f(2);\n");
  expect_loads("a.sdfr", "scene = field(p => length(p) - 1).translate([1, 0, 0]);\n");
  expect_loads("a.sdfr", "scene = field(p => (0 < p.x) < 1 ? length(p) - 1 : 2);\n");
  expect_loads("a.sdfr", "scene = field(p => length(p) - 1, lipschitz: 1);\n");
  expect_loads("a.sdfr", "scene = sphere(1).warp(p => [p.x * cos(p.y * pi), p.y, p.z]);\n");
  expect_loads("a.sdfr", "scene = sphere(1).displace(p => 0.1 * sin(p.x * 10));\n");
  expect_loads("a.sdfr", "view { center: [0, 0], size: 4 }\nrender { style: \"sign\" }\n"
                         "scene = field2d(p => length(p.xy) - 1) | circle(0.5).translate([1, 0]);\n");
  expect_loads("a.sdfr", "let rad = 1e38;\nscene = sphere(1).translate([0, 0, 0.5deg]);\n");
  expect_loads("a.sdfr", "scene = smooth_union(sphere(1), box([1, 1, 1]), 0);\n");
  expect_loads("a.sdfr", "let r = 1;\r\nscene = sphere(r);\r\n");
  expect_loads("a.sdfr", "\tscene\t=\tsphere(1);\n");
  expect_loads("a.sdfr", "scene = sphere(1);\nlight { direction: [0, -1, 0] };\n");
  // Functions bound to names (a closure over the names' scope must not leak: see the ASan build).
  expect_loads("a.sdfr", "fn mk(r) = p => length(p) - r;\nlet f = mk(1);\nlet g = p => f(p) + 0;\nscene = field(g);\n");
}

}  // namespace
}  // namespace sdfray
