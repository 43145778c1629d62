// Boost.Asio's and Boost.Beast's compiled parts, once for the whole build: imucap::web defines
// BOOST_ASIO_SEPARATE_COMPILATION and BOOST_BEAST_SEPARATE_COMPILATION for itself and every target that links it, so
// the files that include their headers compile only the templates they use.
#include <boost/asio/impl/src.hpp>
#include <boost/beast/src.hpp>
