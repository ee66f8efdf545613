# No action model: u = argmin over Omega of J(x, u), Eq. (14), scored exactly.
model: null
