"""The cadpath studio (browser front end on viser); ``app.state`` holds the document without viser."""
