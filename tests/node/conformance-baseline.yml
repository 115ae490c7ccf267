# Expected failures of `conformance server` against RoboHarness: only scenarios that call the
# reference server's fixtures (test_* tools and prompts, test:// resources). Every generic scenario
# (initialize, ping, listing, logging, completion, subscriptions, multiple streams, DNS rebinding) must pass.
server:
  - tools-call-image                # calls fixture tool test_image_content
  - tools-call-audio                # calls fixture tool test_audio_content
  - tools-call-embedded-resource    # calls fixture tool test_embedded_resource
  - tools-call-mixed-content        # calls fixture tool test_multiple_content_types
  - tools-call-with-logging         # calls fixture tool test_tool_with_logging
  - tools-call-with-progress        # calls fixture tool test_tool_with_progress
  - tools-call-sampling             # calls fixture tool test_sampling
  - tools-call-elicitation          # calls fixture tool test_elicitation
  - elicitation-sep1034-defaults    # calls fixture tool test_elicitation_sep1034_defaults
  - elicitation-sep1330-enums       # calls fixture tool test_elicitation_sep1330_enums
  - resources-read-text             # reads fixture resource test://static-text
  - resources-read-binary           # reads fixture resource test://static-binary
  - resources-templates-read        # reads fixture template test://template/{id}/data
  - prompts-get-simple              # gets fixture prompt test_simple_prompt
  - prompts-get-with-args           # gets fixture prompt test_prompt_with_arguments
  - prompts-get-embedded-resource   # gets fixture prompt test_prompt_with_embedded_resource
  - prompts-get-with-image          # gets fixture prompt test_prompt_with_image
