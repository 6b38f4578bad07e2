// @ui label="x"
override a: bool = true;
