#pragma once
// A fixture of tests/CMakeLists.txt (layering.umbrella_rejects_a_missing_header).
