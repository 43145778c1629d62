#pragma once
// Standalone Asio, included through this header only: g++ 12 reports -Wnull-dereference inside Asio's scheduler
// once it is inlined into our code (a false positive in a system header).

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <asio.hpp>
#pragma GCC diagnostic pop
