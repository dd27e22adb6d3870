//! Energy densities of the local jet with exact gradients and Hessians.
