# Writes the scene file INPUT as a C++ string constant into OUTPUT (run at build time).
file(READ ${INPUT} text)
file(WRITE ${OUTPUT} "// Generated from ${INPUT}; do not edit.\n#include \"formats/scene_file.h\"\n"
  "namespace frameless {\nconst char* const kBuiltinSceneJson = R\"frameless_scene(${text})frameless_scene\";\n}\n")
