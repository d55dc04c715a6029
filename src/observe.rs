pub struct Observer;
