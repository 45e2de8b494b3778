#pragma once
/// \file
/// The tensors of hype's reference networks: dense float32 arrays in row-major (C-contiguous) order,
/// the layout of PyTorch's contiguous tensors, with up to four dimensions.
///
/// Conventions of the layers: a sequence of feature vectors is [N, E] (N rows of E features); an image
/// is [C, H, W] (one sample; channel, then row, then column: the layout of hype::raster_tensor).
/// Eigen views (row-major maps, optionally with a row stride) give the matrix products.

#include <algorithm>
#include <array>
#include <cstddef>
#include <initializer_list>
#include <span>
#include <string>
#include <vector>

#include "hype/core/eigen.hpp"
#include "hype/core/error.hpp"

namespace hype::nn {

using row_matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using matrix_map = Eigen::Map<row_matrix>;
using const_matrix_map = Eigen::Map<const row_matrix>;
/// Row-major views with a row stride (rows of a wider matrix).
using strided_map = Eigen::Map<const row_matrix, 0, Eigen::OuterStride<>>;
using strided_mut_map = Eigen::Map<row_matrix, 0, Eigen::OuterStride<>>;

/// A row-vector view of n values.
[[nodiscard]] inline Eigen::Map<const Eigen::RowVectorXf> row_vector(const float* p, std::size_t n) {
    return Eigen::Map<const Eigen::RowVectorXf>(p, static_cast<Eigen::Index>(n));
}

/// A shape of up to four dimensions.
struct shape {
    std::array<std::size_t, 4> d{0, 0, 0, 0};
    std::size_t rank = 0;

    shape() = default;
    shape(std::initializer_list<std::size_t> dims) {
        if (dims.size() > 4) throw invalid_argument("nn::shape: at most four dimensions");
        for (std::size_t v : dims) d[rank++] = v;
    }
    [[nodiscard]] std::size_t numel() const noexcept {
        std::size_t n = 1;
        for (std::size_t i = 0; i < rank; ++i) n *= d[i];
        return rank ? n : 0;
    }
    [[nodiscard]] std::size_t operator[](std::size_t i) const noexcept { return d[i]; }
    friend bool operator==(const shape& a, const shape& b) noexcept {
        if (a.rank != b.rank) return false;
        for (std::size_t i = 0; i < a.rank; ++i)
            if (a.d[i] != b.d[i]) return false;
        return true;
    }
    [[nodiscard]] std::string str() const {
        std::string s = "[";
        for (std::size_t i = 0; i < rank; ++i) s += (i ? ", " : "") + std::to_string(d[i]);
        return s + "]";
    }
};

/// An owning float32 tensor. resize() keeps the capacity, so a tensor reused as a workspace stops
/// allocating once it has seen its largest shape.
class tensor {
public:
    tensor() = default;
    explicit tensor(const shape& s) { resize(s); }
    tensor(const shape& s, std::span<const float> values) {
        resize(s);
        if (values.size() != data_.size())
            throw invalid_argument("nn::tensor: " + std::to_string(values.size()) + " values for shape " + s.str());
        std::copy(values.begin(), values.end(), data_.begin());
    }

    void resize(const shape& s) {
        shape_ = s;
        data_.resize(s.numel());
    }
    void zero() noexcept { std::fill(data_.begin(), data_.end(), 0.0f); }

    [[nodiscard]] const shape& dims() const noexcept { return shape_; }
    [[nodiscard]] std::size_t dim(std::size_t i) const noexcept { return shape_[i]; }
    [[nodiscard]] std::size_t rank() const noexcept { return shape_.rank; }
    [[nodiscard]] std::size_t size() const noexcept { return data_.size(); }
    [[nodiscard]] bool empty() const noexcept { return data_.empty(); }
    [[nodiscard]] float* data() noexcept { return data_.data(); }
    [[nodiscard]] const float* data() const noexcept { return data_.data(); }
    [[nodiscard]] std::span<float> values() noexcept { return data_; }
    [[nodiscard]] std::span<const float> values() const noexcept { return data_; }
    [[nodiscard]] float& operator[](std::size_t i) noexcept { return data_[i]; }
    [[nodiscard]] float operator[](std::size_t i) const noexcept { return data_[i]; }

    /// The tensor as a matrix of rows x cols (row-major); rows * cols must equal size().
    [[nodiscard]] matrix_map as_matrix(std::size_t rows, std::size_t cols) {
        check_matrix(rows, cols);
        return matrix_map(data_.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    }
    [[nodiscard]] const_matrix_map as_matrix(std::size_t rows, std::size_t cols) const {
        check_matrix(rows, cols);
        return const_matrix_map(data_.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
    }
    /// A 2-D tensor as its matrix.
    [[nodiscard]] matrix_map matrix() { return as_matrix(shape_[0], shape_.rank > 1 ? shape_[1] : 1); }
    [[nodiscard]] const_matrix_map matrix() const { return as_matrix(shape_[0], shape_.rank > 1 ? shape_[1] : 1); }

private:
    void check_matrix(std::size_t rows, std::size_t cols) const {
        if (rows * cols != data_.size())
            throw invalid_argument("nn::tensor: a " + std::to_string(rows) + " x " + std::to_string(cols) +
                                   " view of a tensor of shape " + shape_.str());
    }
    shape shape_{};
    std::vector<float> data_;
};

}  // namespace hype::nn
