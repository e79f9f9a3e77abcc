// The Bullet Stack domain (appendix C.2), behind the CMake target apes::stack (adds Bullet).
#pragma once

#include "apes/stack/panda.hpp"
#include "apes/stack/scene.hpp"
#include "apes/stack/settings.hpp"
#include "apes/stack/stack_env.hpp"
